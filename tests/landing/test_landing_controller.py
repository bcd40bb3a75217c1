"""Landing controller configuration checks."""

import pytest

from uadlib.landing.controller import LandingConfig


def test_bad_config_raises():
    with pytest.raises(ValueError, match="descent_rate"):
        LandingConfig(descent_rate=0.0)
    with pytest.raises(ValueError, match="commit_height_m"):
        LandingConfig(commit_height_m=6.0)
    with pytest.raises(ValueError, match="target_model"):
        LandingConfig(target_model="imm")
