"""Shared test setup: hypothesis profiles.

``ci`` runs the fuzz tests with enough examples that together they exceed 2000 (``.ci/run``
exports ``HYPOTHESIS_PROFILE=ci``); ``dev``, the default, is a quick pass for the edit loop.
"""

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=900, deadline=None, derandomize=False,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                           HealthCheck.data_too_large])
settings.register_profile(
    "dev", max_examples=120, deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                           HealthCheck.data_too_large])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))
