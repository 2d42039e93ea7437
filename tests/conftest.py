import os

from hypothesis import HealthCheck, settings

# "ci" is the profile CI uses (and the default): enough examples for the law tests to mean
# something. "dev" is a quick local loop: HYPOTHESIS_PROFILE=dev pytest.
settings.register_profile(
    "ci",
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile("dev", max_examples=30, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
