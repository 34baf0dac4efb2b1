"""Two-stage training under a CPU budget, with checkpoints, resume and optional DDP.

One *run* (:class:`RunSpec`) trains one network on one set until its budget of **CPU seconds of the
training process** (``time.process_time``; with ``torch.set_num_threads(1)`` that is one core's
wall time) or its epoch count is used up, whichever comes first. A run may instead be given a budget
of **optimiser steps** (``budget_steps``, ``--steps``): at the same batch size and number of
processes the same compute on any machine, so that how fast a shared machine happens to run does not
change how far a model trains. The paper's schedule (Adam 1e-3,
step decay every 5 epochs, stage 1: 100 epochs / batch 32, stage 2: 500 epochs / batch 16) is the
same code with ``budget_s=None`` and those epochs (``--paper-schedule``); on this 2-core VM the
budget ends runs long before (the model card states the steps, samples and epochs a run got).

Modes of a run:

* ``all``: train every parameter (stage 1; the baselines' fine-tuning; "w/o fine-tune" from scratch);
* ``radar``: FuseGrasp stage 2 as the paper has it: load the stage-1 CVAE, freeze it (parameters and
  batch-norm statistics), train only the radar path (encoder, fusion layer, decoder corrections, blend).

A checkpoint (model, optimiser, scheduler, step, epoch, CPU seconds used, NumPy and torch generator
states) is written atomically every ``ckpt_every_s`` CPU seconds and at the end; starting a run whose
checkpoint exists resumes it (a finished one is returned as is). Under ``torchrun`` (``WORLD_SIZE``
> 1) each rank takes every WORLD_SIZE-th sample of a batch order shared by all ranks, gradients are
averaged by DDP (gloo on CPU, nccl on GPUs) and rank 0 writes the checkpoint.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from fusegrasp.infer.preprocess import RADAR_PLANES_M

from .data import DepthSet, batch_tensors
from .losses import LossConfig, kl_warmup_scale, total_loss
from .nets import MODEL_KINDS, CameraCVAE, FuseGraspNet, NetConfig, build_model

__all__ = ["RunSpec", "train_run", "load_model", "make_model", "RECIPES", "recipe_runs", "flip_batch", "main"]


@dataclass
class RunSpec:
    """One training run.

    Attributes
    ----------
    name : run name (checkpoint ``<out>/<name>.pt``)
    kind : ``cvae`` | ``fused`` | ``direct`` | ``unet``
    mode : ``all`` | ``radar``
    data : dataset key (``stage1`` / ``stage2``) resolved by the caller
    init : name of the run whose weights start this one (None = fresh init)
    budget_s : CPU-second budget (None = epochs only)
    budget_steps : optimiser-step budget; when set, ``budget_s`` must be None (CPU seconds are still
        counted and reported)
    epochs, batch, lr, step_epochs, gamma : schedule (Adam, StepLR per epoch)
    seed : seeds the initialisation, the batch order and the latent sampling
    net : NetConfig fields; loss : LossConfig fields
    augment : flip each training sample left–right and up–down at random (inputs, radar and ground
        truth together; the radar image lies in the camera's view, so the pair stays consistent)
    kl_warmup_steps : α rises linearly from 0 over this many steps in a run that starts from a fresh
        initialisation (``init`` None); runs that start from trained weights use α throughout
    """
    name: str
    kind: str
    mode: str = "all"
    data: str = "stage1"
    init: str | None = None
    budget_s: float | None = 180.0
    epochs: int = 100
    batch: int = 8
    lr: float = 1e-3
    step_epochs: int = 5
    gamma: float = 0.5
    seed: int = 0
    net: dict = field(default_factory=dict)
    loss: dict = field(default_factory=dict)
    ckpt_every_s: float = 60.0
    kl_warmup_steps: int = 0
    augment: bool = False
    budget_steps: int | None = None

    def __post_init__(self):
        if self.budget_steps is None:
            return
        if self.budget_steps < 1:
            raise ValueError(f"run {self.name}: a step budget must be ≥ 1, not {self.budget_steps}")
        if self.budget_s is not None:
            raise ValueError(f"run {self.name}: a step budget ({self.budget_steps}) replaces the CPU budget "
                             f"({self.budget_s} s): set budget_s to None")


#: RunSpec fields added after checkpoints were written, with the value that means "as before": a
#: checkpoint without them resumes as that spec
_LATER_FIELDS = {"budget_steps": None}


def make_model(kind: str, net: dict) -> torch.nn.Module:
    """A fresh network of ``kind`` with NetConfig fields ``net``."""
    return build_model(kind, NetConfig(**net))


def load_model(path) -> tuple[torch.nn.Module, dict]:
    """(model in eval mode, checkpoint dict) from a checkpoint file."""
    ck = torch.load(path, map_location="cpu", weights_only=False)
    spec = ck["spec"]
    m = make_model(spec["kind"], spec["net"])
    m.load_state_dict(ck["model"])
    m.eval()
    return m, ck


def _dist():
    ws = int(os.environ.get("WORLD_SIZE", "1"))
    if ws > 1 and not torch.distributed.is_initialized():
        torch.distributed.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    rank = torch.distributed.get_rank() if ws > 1 else 0
    return ws, rank


def _init_weights(model, spec: RunSpec, out: Path):
    if spec.init is None:
        return
    src, _ = load_model(out / f"{spec.init}.pt")
    if isinstance(model, FuseGraspNet) and isinstance(src, CameraCVAE):
        model.cvae.load_state_dict(src.state_dict())
    else:
        model.load_state_dict(src.state_dict())


def _trainable(model, spec: RunSpec):
    if spec.mode == "radar":
        if not isinstance(model, FuseGraspNet):
            raise ValueError("mode 'radar' needs kind 'fused'")
        for p in model.camera_parameters():
            p.requires_grad_(False)
        return model.radar_parameters()
    if spec.mode != "all":
        raise ValueError(f"unknown mode {spec.mode!r}")
    return list(model.parameters())


def _set_train_mode(model, spec: RunSpec):
    model.train()
    if spec.mode == "radar":
        model.cvae.eval()          # frozen batch-norm statistics: the stage-1 model stays as it was


def flip_batch(x: dict, gt: torch.Tensor, flips: np.ndarray) -> tuple[dict, torch.Tensor]:
    """Flip sample i of every input and the ground truth left–right where ``flips[i, 0]`` and
    up–down where ``flips[i, 1]`` (a (B, 2) bool array).

    The D435 intrinsics' principal point is within 3 px of the image centre, so the surface normals
    of a flipped depth map differ by well under a degree from a true mirror view.
    """
    def apply(t):
        t = t.clone()
        for i, (lr, ud) in enumerate(flips):
            dims = [d for d, f in ((-1, lr), (-2, ud)) if f]
            if dims:
                t[i] = torch.flip(t[i], dims)
        return t

    return {k: apply(v) for k, v in x.items()}, apply(gt)


def _atomic_save(obj, path: Path):
    tmp = path.with_suffix(".tmp")
    torch.save(obj, tmp)
    tmp.replace(path)


def train_run(spec: RunSpec, data: DepthSet, out, *, log=print, max_steps: int | None = None) -> dict:
    """Train (or resume, or return the finished) run ``spec`` on ``data``; checkpoint ``out/<name>.pt``.

    Parameters
    ----------
    spec : RunSpec
    data : DepthSet (the run's training set)
    out : folder of checkpoints (``spec.init`` is read from there too)
    log : callable for progress lines (rank 0 only)
    max_steps : stop after this many optimiser steps in total (tests)

    Returns
    -------
    The checkpoint dict (``model`` state, ``history``, ``step``, ``epoch``, ``cpu_s``, ``samples``,
    ``done``, ``spec``).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ck_path = out / f"{spec.name}.pt"
    world, rank = _dist()
    torch.manual_seed(spec.seed)
    model = make_model(spec.kind, spec.net)
    if data.has_radar:     # a radar input the set lacks would be fed as zeros: say so instead
        for field, flag in (("radar_height", model.cfg.radar_height), ("radar_planes", model.cfg.radar_planes)):
            if flag and getattr(data, field) is None:
                raise ValueError(f"run {spec.name}: the network takes {field} and the training set has none "
                                 "(`fusegrasp dataset add-height <set>`)")
    lcfg = LossConfig(**spec.loss)
    _init_weights(model, spec, out)
    params = _trainable(model, spec)
    opt = torch.optim.Adam(params, lr=spec.lr)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=spec.step_epochs, gamma=spec.gamma)
    rng = np.random.default_rng([spec.seed, 7])
    gen = torch.Generator().manual_seed(spec.seed + 1000 * rank)
    state = {"step": 0, "epoch": 0, "cpu_s": 0.0, "samples": 0, "history": [], "done": False, "pos": 0,
             "order": None}
    if ck_path.is_file():
        ck = torch.load(ck_path, map_location="cpu", weights_only=False)
        if {**_LATER_FIELDS, **ck["spec"]} != asdict(spec):
            raise ValueError(f"{ck_path}: checkpoint of a different run spec; remove it or rename the run")
        if ck.get("train_samples", len(data)) != len(data):
            raise ValueError(f"{ck_path}: checkpoint trained on {ck['train_samples']} samples, this set has {len(data)}; "
                             "remove it or use another output folder")
        model.load_state_dict(ck["model"])
        if ck["done"]:
            return ck
        opt.load_state_dict(ck["opt"])
        sched.load_state_dict(ck["sched"])
        rng.bit_generator.state = ck["rng_np"]
        gen.set_state(ck["rng_torch"])
        state = {k: ck[k] for k in state}
        log(f"{spec.name}: resuming at step {state['step']} (epoch {state['epoch']}, {state['cpu_s']:.0f} CPU-s)")
    ddp = torch.nn.parallel.DistributedDataParallel(model) if world > 1 else model
    n = len(data)
    per_step = spec.batch * world
    if n < per_step:
        raise ValueError(f"{spec.name}: {n} samples < one global batch of {per_step}")
    steps_per_epoch = n // per_step

    def snapshot(done):
        return {"model": model.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
                "rng_np": rng.bit_generator.state, "rng_torch": gen.get_state(), "spec": asdict(spec),
                **{k: state[k] for k in state if k != "done"}, "done": done, "world_size": world,
                "threads": torch.get_num_threads(), "train_samples": n}

    t_mark = time.process_time()
    last_ck = state["cpu_s"]
    _set_train_mode(model, spec)
    while True:
        if state["order"] is None or state["pos"] >= steps_per_epoch:
            if state["order"] is not None:
                state["epoch"] += 1
                sched.step()
            state["order"] = rng.permutation(n)[: steps_per_epoch * per_step].reshape(steps_per_epoch, per_step)
            state["pos"] = 0
        stop = state["epoch"] >= spec.epochs or (spec.budget_s is not None and state["cpu_s"] >= spec.budget_s) or \
            (max_steps is not None and state["step"] >= max_steps) or \
            (spec.budget_steps is not None and state["step"] >= spec.budget_steps)
        if world > 1:
            flag = torch.tensor([float(stop)])
            torch.distributed.all_reduce(flag, op=torch.distributed.ReduceOp.MAX)
            stop = bool(flag.item())
        if stop:
            break
        idx = state["order"][state["pos"]][rank::world]
        x, gt, tmask = batch_tensors(data, idx)
        if spec.augment:      # the transparent mask rides in the input dict so that it flips with the rest
            x, gt = flip_batch({**x, "transparent": tmask}, gt, rng.random((len(idx), 2)) < 0.5)
            tmask = x.pop("transparent")
        o = ddp(**x, generator=gen)
        kl_scale = kl_warmup_scale(state["step"], spec.kl_warmup_steps) if spec.init is None else 1.0
        loss, parts = total_loss(o, gt, lcfg, kl_scale, transparent=tmask)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        state["pos"] += 1
        state["step"] += 1
        state["samples"] += per_step
        now = time.process_time()
        state["cpu_s"] += now - t_mark
        t_mark = now
        if state["step"] % 10 == 1 or state["step"] <= 3:
            state["history"].append({"step": state["step"], "epoch": state["epoch"], "cpu_s": round(state["cpu_s"], 2),
                                     "lr": opt.param_groups[0]["lr"], **{k: round(v, 5) for k, v in parts.items()}})
            if rank == 0:
                log(f"{spec.name}: step {state['step']}{'' if spec.budget_steps is None else '/' + str(spec.budget_steps)} "
                    f"ep {state['epoch']} {state['cpu_s']:.0f}{'' if spec.budget_s is None else '/' + str(spec.budget_s)} CPU-s "
                    f"loss {parts['total']:.3f} (d {parts['depth']:.3f} kl {parts['kl']:.2f} sn {parts['normal']:.1f})")
        if rank == 0 and state["cpu_s"] - last_ck >= spec.ckpt_every_s:
            _atomic_save(snapshot(False), ck_path)
            last_ck = state["cpu_s"]
    if rank == 0 and spec.budget_steps is not None and state["step"] < spec.budget_steps:
        log(f"{spec.name}: the epoch cap ({spec.epochs}) ended the run at step {state['step']} of its "
            f"{spec.budget_steps}-step budget")
    ck = snapshot(True)
    if rank == 0:
        _atomic_save(ck, ck_path)
    model.eval()
    return ck


# ------------------------------------------------------------------------------------------ recipes
#: final model → the runs that make it (in order) and the run whose checkpoint is the model.
#: B1/B2 = stage-1/stage-2 budgets; every final model gets B1 + B2 except ``wo_radar`` (B1).
RECIPES = {
    "fused": [("s1_cvae", "cvae", "all", "stage1", None, "B1", {}), ("fused", "fused", "radar", "stage2", "s1_cvae", "B2", {})],
    # not the paper: stage 2 trains the whole network (the stage-1 CVAE too) with the radar path
    "fused_unfrozen": [("s1_cvae", "cvae", "all", "stage1", None, "B1", {}),
                       ("fused_unfrozen", "fused", "all", "stage2", "s1_cvae", "B2", {})],
    "camera": [("s1_cvae", "cvae", "all", "stage1", None, "B1", {}), ("camera", "cvae", "all", "stage2", "s1_cvae", "B2", {})],
    "wo_radar": [("s1_cvae", "cvae", "all", "stage1", None, "B1", {})],
    "direct": [("s1_direct", "direct", "all", "stage1", None, "B1", {}), ("direct", "direct", "all", "stage2", "s1_direct", "B2", {})],
    "unet": [("s1_unet", "unet", "all", "stage1", None, "B1", {}), ("unet", "unet", "all", "stage2", "s1_unet", "B2", {})],
    "wo_finetune": [("wo_finetune", "fused", "all", "stage2", None, "B12", {})],
    "wo_rgb": [("s1_cvae_norgb", "cvae", "all", "stage1", None, "B1", {"use_rgb": False}),
               ("wo_rgb", "fused", "radar", "stage2", "s1_cvae_norgb", "B2", {"use_rgb": False})],
    "wo_depth": [("s1_cvae_nodepth", "cvae", "all", "stage1", None, "B1", {"use_depth": False}),
                 ("wo_depth", "fused", "radar", "stage2", "s1_cvae_nodepth", "B2", {"use_depth": False})],
}
#: final model → checkpoint name
FINAL = {k: v[-1][0] for k, v in RECIPES.items()}
#: the camera-only models (no radar input)
CAMERA_ONLY = ("camera", "wo_radar", "unet")


def recipe_runs(model: str, *, seed: int, budget1_s: float | None, budget2_s: float | None, batch1: int = 8,
                batch2: int = 8, epochs1: int = 100, epochs2: int = 500, loss: dict | None = None,
                kl_warmup_steps: int = 300, augment: bool = True, radar_height: bool = True,
                decoder_fusion: int = 0, transparent_weight: float = 5.0, radar_planes: bool = False,
                steps: dict[str, int] | None = None, radar_blend: bool = False) -> list[RunSpec]:
    """The :class:`RunSpec` list that trains final model ``model`` (a key of :data:`RECIPES`);
    ``radar_height``: the networks that see the radar (``fused``, ``direct``) also take its height
    channel (``NetConfig.radar_height``); ``radar_planes``: they also take the z-stack's focus planes
    (``NetConfig.radar_planes``); ``decoder_fusion``: ``NetConfig.decoder_fusion`` of every
    FuseGrasp network (``fused``, ``fused_unfrozen``, ``wo_finetune``, ``wo_rgb``, ``wo_depth``);
    ``transparent_weight``: ``LossConfig.transparent_weight`` of every run on the stage-2 set (stage 1
    keeps the paper's unweighted sum; why 5: docs/depth-model.md, Loss); ``steps``: run name → optimiser-step
    budget, which then replaces the CPU budgets for every run of the model (each run must have one);
    ``radar_blend``: ``NetConfig.radar_blend`` (the shipped recipe) for every FuseGrasp network."""
    if model not in RECIPES:
        raise ValueError(f"unknown model {model!r}; known: {sorted(RECIPES)}")
    budgets = {"B1": budget1_s, "B2": budget2_s,
               "B12": None if budget1_s is None or budget2_s is None else budget1_s + budget2_s}
    out = []
    missing = [r[0] for r in RECIPES[model] if steps is not None and r[0] not in steps]
    if missing:
        raise ValueError(f"model {model}: no step budget for run(s) {', '.join(missing)} (--steps RUN=N,...)")
    for name, kind, mode, data, init, b, net in RECIPES[model]:
        s1 = data == "stage1"
        ep = epochs1 if s1 else (epochs2 if b != "B12" else epochs1 + epochs2)
        net = {**net, **({"radar_height": True} if radar_height and MODEL_KINDS[kind][1] else {}),
               **({"radar_planes": len(RADAR_PLANES_M)} if radar_planes and MODEL_KINDS[kind][1] else {}),
               **({"decoder_fusion": decoder_fusion} if decoder_fusion and kind == "fused" else {}),
               **({"radar_blend": True} if radar_blend and kind == "fused" else {})}
        out.append(RunSpec(name=name, kind=kind, mode=mode, data=data, init=init,
                           budget_s=budgets[b] if steps is None else None,
                           budget_steps=None if steps is None else steps[name], epochs=ep,
                           batch=batch1 if s1 else batch2, seed=seed, net=net,
                           loss={**(loss or {}), **({"transparent_weight": transparent_weight}
                                                     if transparent_weight != 1.0 and not s1 else {})},
                           kl_warmup_steps=kl_warmup_steps, augment=augment))
    return out


def _step_budgets(text: str) -> dict[str, int]:
    """``--steps`` value ``RUN=N,RUN=N`` → {run: N}."""
    out = {}
    for item in text.split(","):
        name, sep, n = (p.strip() for p in item.partition("="))
        if not name or not sep or not n.isdigit() or int(n) < 1:
            raise argparse.ArgumentTypeError(f"{item!r}: expected RUN=N with N a whole number ≥ 1")
        if name in out:
            raise argparse.ArgumentTypeError(f"run {name!r} given twice")
        out[name] = int(n)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fusegrasp_models.train", description=__doc__.split("\n")[0])
    ap.add_argument("--models", default="fused,camera,wo_radar", help=f"comma list of {sorted(RECIPES)} or 'all'")
    ap.add_argument("--stage1", required=True, help="stage-1 RGB-D dataset folder")
    ap.add_argument("--stage2", required=True, help="stage-2 RGB-D-radar dataset folder")
    ap.add_argument("--out", required=True, help="checkpoint folder (one per seed)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget1", type=float, help="stage-1 CPU seconds per model (default 180)")
    ap.add_argument("--budget2", type=float, help="stage-2 CPU seconds per model (default 90)")
    ap.add_argument("--batch1", type=int, default=8)
    ap.add_argument("--batch2", type=int, default=8)
    ap.add_argument("--limit1", type=int, help="use the first N stage-1 views")
    ap.add_argument("--limit2", type=int, help="use the first N stage-2 views (a smaller radar set)")
    ap.add_argument("--paper-schedule", action="store_true",
                    help="no CPU budget: 100 epochs / batch 32, then 500 epochs / batch 16 (paper)")
    ap.add_argument("--kl-warmup", type=int, default=300, help="steps over which α rises from 0 (runs from scratch)")
    ap.add_argument("--depth-sigma", type=float, default=LossConfig.depth_sigma_m,
                    help="depth noise σ (m) of the L_d likelihood (the KL/depth balance)")
    ap.add_argument("--no-augment", action="store_true", help="no random flips of the training samples")
    ap.add_argument("--no-radar-height", action="store_true",
                    help="radar networks see the magnitude only, without the height channel")
    ap.add_argument("--decoder-fusion", type=int, default=0, choices=range(4),
                    help="FuseGrasp networks: the radar also corrects the decoder after its first K blocks "
                         "(0 = the paper: latent only; the shipped recipe: 3)")
    ap.add_argument("--radar-blend", action="store_true",
                    help="FuseGrasp networks: the output moves towards the depth the radar's top implies, by a "
                         "learnt per-pixel weight (the shipped recipe; needs --decoder-fusion 3)")
    ap.add_argument("--transparent-weight", type=float, default=5.0,
                    help="stage-2 runs: L_d counts transparent pixels W times (default 5; 1 = the paper's plain sum)")
    ap.add_argument("--radar-planes", action="store_true",
                    help="radar networks also see the z-stack's focus planes (sets with radar_planes1.npz)")
    ap.add_argument("--steps", type=_step_budgets, metavar="RUN=N,...",
                    help="optimiser-step budgets per run (e.g. s1_cvae=691,fused_unfrozen=174,camera=230), "
                         "instead of --budget1/--budget2; every run of the chosen models needs one")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    models = list(RECIPES) if a.models == "all" else a.models.split(",")
    if a.steps is not None:
        if a.paper_schedule:
            ap.error("--steps and --paper-schedule: choose one")
        if a.budget1 is not None or a.budget2 is not None:
            ap.error("--steps replaces --budget1/--budget2: give one or the other")
        known = {r[0] for m in models for r in RECIPES.get(m, ())}
        if set(a.steps) - known:
            ap.error(f"--steps: no run named {', '.join(sorted(set(a.steps) - known))} in --models {a.models} "
                     f"(its runs: {', '.join(sorted(known))})")
        if known - set(a.steps):
            ap.error(f"--steps: no step budget for run(s) {', '.join(sorted(known - set(a.steps)))} of --models {a.models}")
    torch.set_num_threads(a.threads)
    from .data import load_set

    sets = {"stage1": load_set(a.stage1, limit=a.limit1), "stage2": load_set(a.stage2, limit=a.limit2)}
    kw = dict(budget1_s=180.0 if a.budget1 is None else a.budget1, budget2_s=90.0 if a.budget2 is None else a.budget2,
              batch1=a.batch1, batch2=a.batch2)
    if a.paper_schedule:
        kw = dict(budget1_s=None, budget2_s=None, batch1=32, batch2=16)
    if a.steps is not None:
        kw["steps"] = a.steps
    kw.update(kl_warmup_steps=a.kl_warmup, loss={"depth_sigma_m": a.depth_sigma}, augment=not a.no_augment,
              radar_height=not a.no_radar_height, decoder_fusion=a.decoder_fusion,
              transparent_weight=a.transparent_weight, radar_planes=a.radar_planes, radar_blend=a.radar_blend)
    done = set()
    for m in models:
        for spec in recipe_runs(m, seed=a.seed, **kw):
            if spec.name in done:
                continue
            t = time.time()
            ck = train_run(spec, sets[spec.data], a.out)
            done.add(spec.name)
            print(json.dumps({"run": spec.name, "steps": ck["step"], "epochs": ck["epoch"], "samples": ck["samples"],
                              "cpu_s": round(ck["cpu_s"], 1), "wall_s": round(time.time() - t, 1)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
