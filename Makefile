# FuseGrasp edge — top-level targets. Each target does its own set-up (scripts/setup.sh is idempotent).
PY := .venv/bin/python
export MPLBACKEND := Agg

.PHONY: setup test test-python test-firmware demo bench clean

setup:
	@scripts/setup.sh

## make test: every test that runs without hardware (firmware unit tests, QEMU, Python suites)
test: setup
	@if [ -f firmware/Makefile ]; then $(MAKE) --no-print-directory -C firmware test; fi
	$(PY) -m pytest -q

## make demo: simulate a scan of a plastic and a glass bowl; write raw, calibrated and background-cancelled images
demo: setup
	$(PY) -m fusegrasp_tools.demo --out out/demo

## make bench: the budget benchmarks (print numbers, assert nothing)
bench: setup
	$(PY) scripts/bench_sar.py
	$(PY) scripts/bench_sim.py
	@if [ -f scripts/bench_firmware.py ]; then $(PY) scripts/bench_firmware.py; fi

clean:
	rm -rf out .pytest_cache
	@if [ -f firmware/Makefile ]; then $(MAKE) -C firmware clean; fi
