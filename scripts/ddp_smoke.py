"""Run a few stage-1 steps under ``torchrun --nproc_per_node N`` on a synthetic set and print each
rank's view; rank 0 writes the checkpoint. Checks that the DDP path of fusegrasp_models.train runs.

    .venv/bin/torchrun --nproc_per_node 2 scripts/ddp_smoke.py /tmp/ddp_out
"""
import sys

import numpy as np
import torch

from fusegrasp_models.data import synthetic_set
from fusegrasp_models.train import RunSpec, train_run

torch.set_num_threads(1)
ds = synthetic_set(8, np.random.default_rng(0))
ck = train_run(RunSpec(name="ddp", kind="cvae", budget_s=None, batch=2, ckpt_every_s=0.0), ds, sys.argv[1], max_steps=3)
w = ck["model"]["cvae.encoder.0.0.weight" if "cvae.encoder.0.0.weight" in ck["model"] else "encoder.0.0.weight"]
print(f"rank {torch.distributed.get_rank()}/{ck['world_size']}: steps {ck['step']}, samples {ck['samples']}, "
      f"weight checksum {float(w.sum()):.6f}")
