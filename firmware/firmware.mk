# Firmware rules (owned by the firmware part). Targets: firmware, native-test.
.PHONY: firmware native-test
firmware:
	@echo "firmware: not built yet"
native-test:
	@echo "native-test: none yet"
