import pytest

from pile_drake.data.collect import CollectConfig
from pile_drake.pile.actions import ActionGridSpec
from pile_drake.pile.params import PileParams
from pile_drake.pile.push_cycle import PushCycle
from pile_drake.scenario import BeamSearch, ClosedLoopScenario, RlsAdaptation
from pile_drake.util.config import Range, check_mapping, check_value


@pytest.mark.parametrize(
    "cls, field, value, message",
    [
        (PileParams, "friction", -1.0, r"PileParams.friction must be in \[0, 10\], got -1.0"),
        (PileParams, "friction", float("nan"), "PileParams.friction must be finite"),
        (PileParams, "solver_iterations", 0, r"PileParams.solver_iterations must be in \[1, 1000\]"),
        (PileParams, "max_settle_time", -1.0, "PileParams.max_settle_time must be in"),
        (PileParams, "damping", 0.0, r"PileParams.damping must be in \(0, 1\]"),
        (PileParams, "count", 2.5, "PileParams.count must be an integer"),
        (PileParams, "count", True, "PileParams.count must be an integer"),
        (PileParams, "spawn_margin", 0.3, "spawn_margin 0.3 m leaves no room"),
        (PileParams, "rest_speed", -0.1, "PileParams.rest_speed must be >= 0"),
        (PileParams, "time_step", float("inf"), "PileParams.time_step must be finite"),
        (PushCycle, "speed", 0.0, "PushCycle.speed must be in"),
        (PushCycle, "latch_delay", 5.0, "latch_delay .* must be shorter than the period"),
        (PushCycle, "min_settle_time", -1.0, "PushCycle.min_settle_time must be >= 0"),
        (ActionGridSpec, "lengths", [0.1, -0.2], r"ActionGridSpec.lengths\[1\] must be in \(0, 10\]"),
        (ActionGridSpec, "lengths", [], "must hold 1 to 100 push lengths"),
        (ActionGridSpec, "headings", 0, "ActionGridSpec.headings must be in"),
        (CollectConfig, "samples", 0, "CollectConfig.samples must be in"),
        (CollectConfig, "contact_fraction", 1.5, "CollectConfig.contact_fraction must be in"),
        (ClosedLoopScenario, "seed", -1, "ClosedLoopScenario.seed must be in"),
        (ClosedLoopScenario, "seed", "three", "ClosedLoopScenario.seed must be an integer, got 'three'"),
        (ClosedLoopScenario, "pushes", 10**6, r"ClosedLoopScenario.pushes must be in \[0, 100000\]"),
        (ClosedLoopScenario, "target_scale", 0.0, "ClosedLoopScenario.target_scale must be in"),
        (ClosedLoopScenario, "model", "hexagon", "unknown foresight model 'hexagon'"),
        (BeamSearch, "horizon", 0, r"BeamSearch.horizon must be in \[1, 10\]"),
        (RlsAdaptation, "forgetting", 0.0, r"RlsAdaptation.forgetting must be in \(0, 1\]"),
    ],
)
def test_every_field_is_checked_by_name(cls, field, value, message):
    with pytest.raises(ValueError, match=message):
        cls(**{field: value})
    # the same check after construction (Drake's YAML loader sets fields, then validates)
    config = cls()
    object.__setattr__(config, field, value)
    with pytest.raises(ValueError, match=message):
        config.validate()


def test_defaults_and_infinite_norm_are_valid():
    for cls in (PileParams, PushCycle, ActionGridSpec, CollectConfig, ClosedLoopScenario):
        cls().validate()
    ClosedLoopScenario(norm=float("inf")).validate()
    with pytest.raises(ValueError, match="ClosedLoopScenario.resolution must be finite|must be an integer"):
        ClosedLoopScenario(resolution=float("inf"))


def test_ranges_and_values():
    assert 0.5 in Range(0, 1) and 0 not in Range(0, 1, lo_open=True) and 2 not in Range(0, 1)
    assert str(Range(0, 1, lo_open=True)) == "in (0, 1]" and str(Range(0.0)) == ">= 0"
    check_value("x", 3, int, Range(1, 5))
    with pytest.raises(ValueError, match="x must be a list"):
        check_value("x", 0.1, list[float])


def test_plain_data_is_checked_with_dotted_keys():
    check_mapping(ClosedLoopScenario, {"seed": 3, "pile": {"friction": 0.5}, "norm": float("inf")})
    with pytest.raises(ValueError, match="unknown key 'pile.bogus'"):
        check_mapping(ClosedLoopScenario, {"pile": {"bogus": 1}})
    with pytest.raises(ValueError, match="'pile.friction' must be in"):
        check_mapping(ClosedLoopScenario, {"pile": {"friction": -1}})
    with pytest.raises(ValueError, match="pile must be a mapping of PileParams fields"):
        check_mapping(ClosedLoopScenario, {"pile": 3})
    with pytest.raises(ValueError, match="the document must be a mapping"):
        check_mapping(ClosedLoopScenario, [1, 2])


def test_from_dict_round_trips_nested_configurations_and_names_unknown_fields():
    sc = ClosedLoopScenario(seed=4, target="L", pile=PileParams(count=30))
    again = ClosedLoopScenario.from_dict(sc.to_dict())
    assert again == sc and isinstance(again.pile, PileParams)
    assert CollectConfig.from_dict(CollectConfig(samples=7).to_dict()).samples == 7
    with pytest.raises(ValueError, match="ClosedLoopScenario has no field 'bogus'"):
        ClosedLoopScenario.from_dict({**sc.to_dict(), "bogus": 1})
