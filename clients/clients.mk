# Client rules (owned by the clients part): the Octave/MATLAB client and the Java client, both
# written from docs/protocol.md alone and tested against docs/protocol/vectors.json and, through its
# pseudo-terminal, the emulator running the real firmware (those tests skip, saying why, when the
# emulator is not available).
#
#   make octave-test   Octave client tests (clients/matlab/tests/run_all.m)
#   make java-test     Java client: JUnit 5 tests, Maven offline (dependencies fetched once)
#   make clients-bench the Octave and Java decoders' speed at 350 Hz, against per-byte baselines
.PHONY: octave-test java-test java-deps clients-bench
CLIENT_TESTS := octave-test java-test

CLIENTS_BUILD := $(BUILD)/clients
MVN := mvn -B -q -Dstyle.color=never -f $(ROOT)/clients/java/pom.xml
# Maven 3.8 prints stray colour resets even in quiet batch mode.
MVN_PLAIN := sed -u 's/\x1b\[0m//g'
# Octave 7 prints this harmless message on every exit; keep it out of the test output.
OCTAVE_QUIET_EXIT := 2> >(grep -v 'ignoring const execution_exception' >&2)

octave-test: firmware emulator
	@cd $(ROOT) && $(PY) clients/tests/with_emulator.py -- octave-cli --no-gui --quiet --no-init-file \
	  --eval "addpath('clients/matlab/tests'); if run_all() > 0, error('octave client tests failed'); end" \
	  $(OCTAVE_QUIET_EXIT)

# Maven needs the network once, for jSerialComm, JUnit and its plugins; afterwards every build is
# offline (-o). The stamp is refreshed when pom.xml changes; an offline build that already works
# (a filled ~/.m2) skips the download.
$(CLIENTS_BUILD)/java-deps.stamp: $(ROOT)/clients/java/pom.xml
	@mkdir -p $(CLIENTS_BUILD)
	@if ! $(MVN) -o -DskipTests test >/dev/null 2>&1; then \
	  echo "java client: fetching Maven dependencies (once)"; \
	  $(MVN) dependency:go-offline && $(MVN) -DskipTests test; \
	fi
	@touch $@

java-deps: $(CLIENTS_BUILD)/java-deps.stamp

java-test: java-deps firmware emulator
	@rm -rf $(CLIENTS_BUILD)/java/surefire-reports
	@set -o pipefail; GLOVE_PYTHON=$(PY) $(MVN) -o test 2>&1 | $(MVN_PLAIN)
	@awk 'match($$0, /<testsuite [^>]*>/) { s = substr($$0, RSTART, RLENGTH); \
	    for (k = split("tests skipped failures errors", f, " "); k > 0; k--) \
	      if (match(s, f[k] "=\"[0-9]+\"")) n[f[k]] += substr(s, RSTART + length(f[k]) + 2, RLENGTH - length(f[k]) - 3) } \
	    END { printf "java client tests: %d run, %d skipped, %d failed\n", n["tests"], n["skipped"], n["failures"] + n["errors"] }' \
	  $(CLIENTS_BUILD)/java/surefire-reports/TEST-*.xml
	@grep -ho 'Assumption failed: [^]<]*' $(CLIENTS_BUILD)/java/surefire-reports/TEST-*.xml | sort -u | \
	  sed 's/^Assumption failed: /java client: skipped: /' || true

clients-bench: java-deps
	@cd $(ROOT) && octave-cli --no-gui --quiet --no-init-file \
	  --eval "addpath('clients/matlab/bench'); glove_bench" $(OCTAVE_QUIET_EXIT)
	@set -o pipefail; $(MVN) -o test-compile 2>&1 | $(MVN_PLAIN)
	@java -cp $(CLIENTS_BUILD)/java/classes:$(CLIENTS_BUILD)/java/test-classes org.glove.client.DecoderBench
