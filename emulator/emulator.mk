# Emulator rules (owned by the emulator part). Target: emulator.
.PHONY: emulator
emulator:
	@echo "emulator: not built yet"
