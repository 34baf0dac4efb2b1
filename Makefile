# FuseGrasp edge — top-level targets. Each target does its own set-up (scripts/setup.sh is idempotent).
PY := .venv/bin/python
export MPLBACKEND := Agg

.PHONY: setup test demo bench clean hil hil-full firmware-host fuzz-long

setup:
	@scripts/setup.sh

## make test: every test that runs without hardware (firmware unit tests, QEMU, Python suites)
test: setup
	@if [ -f firmware/Makefile ]; then $(MAKE) --no-print-directory -C firmware test; fi
	$(PY) -m pytest -q

## make fuzz-long: the property-based suites (files named test_fuzz_*.py) with many more examples each
fuzz-long: setup
	FUSEGRASP_FUZZ_PROFILE=long $(PY) -m pytest -q -p no:cacheprovider $$(git ls-files '*test_fuzz_*.py')

## make hil: the HIL suite against real hardware where found (FUSEGRASP_RADAR, USB discovery), else QEMU + the emulator;
## the summary says which. make hil-full: the same with the full 161 x 88 scan through the emulator (~1-2 min more).
hil: setup firmware-host
	$(PY) -m pytest -q -rA hil_tests

hil-full: setup firmware-host
	FUSEGRASP_HIL_FULL=1 $(PY) -m pytest -q -rA -s hil_tests/test_fullscan_hil.py
	$(PY) scripts/clock_residual.py --out docs/figures/clock_residual.png
	$(PY) scripts/fault_table.py

firmware-host:
	@$(MAKE) --no-print-directory -C firmware -s host qemu

## make demo: simulate a scan of a plastic and a glass bowl; write raw, calibrated and background-cancelled images;
## then the whole cycle (`fusegrasp run --emulated`, reduced raster) on the emulators' default table: figures
## out/demo/run/scan-N.png, the session out/demo/run/run.mcap, the summary
GRASP_MODEL := $(if $(wildcard host/fusegrasp/models/grasp.onnx),,--grasp-model hil_tests/fixtures/grasp_small/grasp.onnx)
demo: setup
	$(PY) -m fusegrasp_sim.demo --out out/demo
	$(PY) -m fusegrasp.cli run --emulated --config host/fusegrasp/config/run_emulated.toml $(GRASP_MODEL) \
		--out out/demo/run --json out/demo/run/summary.json

## make bench: the budget benchmarks (print numbers, assert nothing)
bench: setup
	$(PY) scripts/bench_sar.py
	$(PY) scripts/bench_sim.py
	$(PY) scripts/bench_firmware.py
	$(PY) scripts/bench_dataset.py
	$(PY) scripts/bench_radar_inputs.py
	$(PY) scripts/bench_depth_model.py
	$(PY) scripts/bench_grasp_model.py
	$(PY) scripts/bench_run.py

clean:
	rm -rf out .pytest_cache
	@if [ -f firmware/Makefile ]; then $(MAKE) -C firmware clean; fi
