"""``python -m fusegrasp_tools.sim``: see :mod:`fusegrasp_tools.sim.cli`."""
from .cli import main

raise SystemExit(main())
