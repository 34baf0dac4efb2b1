"""``fusegrasp run``: the host app end to end (docs/run.md).

* :mod:`.config`: the run TOML (the project's sections and ``[run]``), checked when read;
* :mod:`.cycle`: the checks before anything moves, the devices by URL, the cycle, faults, the summary;
* :mod:`.session`: the run's MCAP session with the stages' products on Foxglove's schemas;
* :mod:`.emulated`: ``--emulated``: the emulators started and their URLs filled in;
* :mod:`.figures`: one figure per scan.
"""
from .config import RunConfig, RunSettings, load_run_config, run_config_from_dict
from .cycle import RunPlan, RunSummary, check_run, open_devices, run_cycle

__all__ = ["RunConfig", "RunSettings", "load_run_config", "run_config_from_dict", "RunPlan", "RunSummary",
           "check_run", "open_devices", "run_cycle"]
