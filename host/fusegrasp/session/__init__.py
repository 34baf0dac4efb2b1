"""Scan sessions in MCAP (docs/session-format.md)."""
from .mcap_session import (LAZY_TOPICS, POSE_DTYPE, TOPIC_ADC, TOPIC_CALIBRATION, TOPIC_CONFIG, TOPIC_FRAMES, TOPIC_POSE, TOPIC_TI_CFG,
                           TOPIC_TRUTH, TOPIC_DEPTH, TOPIC_COLOR, TOPIC_INTRINSICS, TOPIC_ARM_CAN, TOPIC_RECORD_STATS,
                           AdcMessage, RadarMessage, Session, SessionError, SessionWriter, open_session)

__all__ = ["LAZY_TOPICS", "POSE_DTYPE", "TOPIC_ADC", "TOPIC_CALIBRATION", "TOPIC_CONFIG", "TOPIC_FRAMES", "TOPIC_POSE", "TOPIC_TI_CFG",
           "TOPIC_TRUTH", "TOPIC_DEPTH", "TOPIC_COLOR", "TOPIC_INTRINSICS", "TOPIC_ARM_CAN", "TOPIC_RECORD_STATS", "AdcMessage", "RadarMessage", "Session", "SessionError", "SessionWriter", "open_session"]
