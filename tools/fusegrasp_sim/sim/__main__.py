"""``python -m fusegrasp_sim.sim``: see :mod:`fusegrasp_sim.sim.cli`."""
from .cli import main

raise SystemExit(main())
