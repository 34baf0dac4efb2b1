"""Datasets in the TransCG layout: writer, loader (ours and real TransCG), set generation
(stage1 / stage2 / test, shards, manifest). See docs/datasets.md."""
from .generate import SETS, generate, grasp_rectangles, parse_shard, scene_plan
from .io import DatasetError, crop_to_aspect, load_sample, read_view, scan_dataset, write_view

__all__ = ["SETS", "generate", "grasp_rectangles", "parse_shard", "scene_plan", "DatasetError", "crop_to_aspect",
           "load_sample", "read_view", "scan_dataset", "write_view"]
