import json

import pytest

from anatomocap.core.errors import InvalidConfig
from anatomocap.core.triangulation import PRESETS, StrategicConfig


def test_paper_preset_is_the_papers_settings():
    paper = PRESETS["paper"]
    assert paper == StrategicConfig()
    assert (paper.acceptance_limit_m, paper.two_ray_multiplier, paper.min_rays) == (0.10, 1.5, 2)


def test_round_trip_through_json():
    config = StrategicConfig(acceptance_limit_m=0.05, two_ray_multiplier=2, min_rays=3, chunk_frames=17)
    again = StrategicConfig.from_dict(json.loads(json.dumps(config.to_dict())))
    assert again == config
    assert isinstance(again.two_ray_multiplier, float)
    assert StrategicConfig.from_dict({"min_rays": 3}) == StrategicConfig(min_rays=3)


@pytest.mark.parametrize(("field", "value"), [
    ("acceptance_limit_m", 0.0), ("acceptance_limit_m", float("nan")), ("acceptance_limit_m", "0.1"),
    ("two_ray_multiplier", 0.9), ("two_ray_multiplier", float("inf")),
    ("min_rays", 1), ("min_rays", 17), ("min_rays", 2.0), ("min_rays", True),
    ("chunk_frames", 0),
])
def test_invalid_values_name_the_field(field, value):
    with pytest.raises(InvalidConfig) as caught:
        StrategicConfig(**{field: value})
    assert caught.value.fields["field"] == field
    assert field in caught.value.detail


def test_unknown_fields_are_rejected():
    with pytest.raises(InvalidConfig, match="acceptance_limit_mm") as caught:
        StrategicConfig.from_dict({"acceptance_limit_mm": 100})
    assert caught.value.fields["unknown"] == ["acceptance_limit_mm"]
