"""Stream synchronisation: device clocks onto host time, radar frames onto arm poses, latency removal."""
from .clock import ClockModel, fit_clock
from .latency import LatencyEstimate, estimate_latency
from .streams import (METHODS, PoseTrack, RadarFrames, SyncedScan, frame_times, pose_track_from_session,
                      radar_frames_from_session, sync_session, synchronise)

__all__ = ["ClockModel", "fit_clock", "LatencyEstimate", "estimate_latency", "METHODS", "PoseTrack", "RadarFrames",
           "SyncedScan", "frame_times", "pose_track_from_session", "radar_frames_from_session", "sync_session",
           "synchronise"]
