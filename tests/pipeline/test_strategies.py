"""The strategy registry of optimize: names, callables, unknown names listing the choices."""
import pytest

from robocell.cli import main
from robocell.errors import StationError
from robocell.pipeline.optimize import Optimized, optimize, optimize_coordinate
from robocell.pipeline.strategies import get_strategy, register_strategy, strategy_names
from robocell.station import load_station


def test_coordinate_is_registered():
    assert "coordinate" in strategy_names()
    assert get_strategy("coordinate") == ("coordinate", optimize_coordinate)


def test_unknown_strategy_lists_the_choices():
    with pytest.raises(StationError) as info:
        get_strategy("partition-typo")
    assert "coordinate" in str(info.value) and "--strategy" in str(info.value)


def test_cli_unknown_strategy_is_bad_input_before_any_work(tmp_path, capsys):
    code = main(["optimize", "cell-2r", "--out", str(tmp_path / "o"), "--strategy", "nope"])
    assert code == 2
    assert "coordinate" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_callable_strategy_is_called_with_the_options():
    seen = {}

    def mine(station, **kw):
        seen.update(kw, station=station.name)
        return Optimized({"cycle_time": 1.0}, None, None, None)

    res = optimize(load_station("cell-2r"), strategy=mine, time_limit=7.0, seed=3)
    assert seen["station"] == "cell-2r" and seen["time_limit"] == 7.0 and seen["seed"] == 3
    assert res.plan["strategy"] == "mine"


def test_a_name_is_registered_once():
    def a(station, **kw):
        return None
    from robocell.pipeline import strategies
    register_strategy("test-only-a", "a test strategy")(a)
    try:
        assert "test-only-a" in strategy_names()
        with pytest.raises(ValueError):
            register_strategy("test-only-a", "another")(lambda station, **kw: None)
    finally:
        strategies.STRATEGIES.pop("test-only-a")
        strategies.DESCRIPTIONS.pop("test-only-a")
