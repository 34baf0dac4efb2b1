"""Test-wide settings shared by every suite.

Property-based tests (hypothesis) run a bounded number of examples in `make test`; `make fuzz-long`
selects the long profile for a thorough run. The profile is picked by FUSEGRASP_FUZZ_PROFILE.
"""
import os

try:
    from hypothesis import HealthCheck, settings
except ImportError:  # the dev extra is not installed: no property tests to configure
    settings = None

if settings is not None:
    # deadline=None: these machines are shared and noisy; a slow example is not a failure.
    settings.register_profile("ci", max_examples=150, deadline=None,
                              suppress_health_check=[HealthCheck.too_slow])
    settings.register_profile("long", max_examples=20000, deadline=None,
                              suppress_health_check=[HealthCheck.too_slow])
    settings.load_profile(os.environ.get("FUSEGRASP_FUZZ_PROFILE", "ci"))
