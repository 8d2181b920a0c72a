"""can_bridge.validate: the [can] section is checked strictly, errors name where, the field and
the allowed values; make_control_path refuses what cannot run on a bus."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import pytest

from abs_mj import can_bridge, scenarios
from abs_mj.can_bridge import CanConfig, validate
from abs_mj.can_testing import build_path, no_bus_left_open  # noqa: F401  (autouse fixture)
from abs_mj.errors import ScenarioError


def test_defaults():
    cfg = validate({}, where="x.toml: can")
    assert cfg == CanConfig()
    assert cfg.enabled is False and cfg.bus.interface == "virtual" and cfg.bus.channel == ""
    assert cfg.sensor.wheel_speed_period_s == 0.01 and cfg.sensor.accel_period_s == 0.01
    assert cfg.fallback_scope == "axle"
    assert not cfg.faults.any
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.enabled = True


def test_full_section():
    cfg = validate(
        {
            "enabled": True,
            "pace_realtime": False,
            "log_file": "run.blf",
            "fallback_scope": "wheel",
            "bus": {
                "interface": "socketcan",
                "channel": "vcan0",
                "bitrate": 500000,
                "options": {"fd": False},
            },
            "sensor": {
                "wheel_speed_period_s": 0.02,
                "wheel_speed_noise_kmh": 0.1,
                "latency_s": 0.002,
            },
            "hydraulic_unit": {"command_timeout_s": 0.08},
            "controller": {"wheel_speed_timeout_s": 0.2, "stuck_samples": 5},
            "controllers": {
                "fl": "fixed_pressure",
                "rr": {"name": "fixed_pressure", "params": {"pressure_bar": 30.0}},
            },
            "faults": {
                "drop_rate": 0.1,
                "messages": ["WHEEL_SPEEDS_FRONT"],
                "start_s": 1.0,
                "end_s": math.inf,
                "silence": [[2.0, 2.5]],
                "sensor": {"fl": {"mode": "stuck", "start_s": 1.5}},
            },
        },
        where="x.toml: can",
    )
    assert cfg.bus.options["fd"] is False
    assert cfg.faults.messages == ("WHEEL_SPEEDS_FRONT",) and cfg.faults.silence == ((2.0, 2.5),)
    assert cfg.faults.sensor[0].wheel == "fl" and cfg.faults.sensor[0].mode == "stuck"
    assert [a.wheel for a in cfg.controllers] == ["fl", "rr"]
    assert cfg.controller_for("rr").params["pressure_bar"] == 30.0


@pytest.mark.parametrize(
    "spec, needle",
    [
        ({"enable": True}, "x.toml: can.enable: unknown field; allowed: ["),
        ({"enabled": 1}, "x.toml: can.enabled: expected a boolean"),
        (
            {"fallback_scope": "car"},
            "x.toml: can.fallback_scope: 'car' is not allowed; allowed: ['axle', 'wheel', 'all']",
        ),
        (
            {"bus": {"interface": "nosuch"}},
            "x.toml: can.bus.interface: 'nosuch' is not allowed; allowed: [",
        ),
        ({"bus": {"bitrate": 1.5}}, "x.toml: can.bus.bitrate: expected an integer"),
        (
            {"bus": {"options": {"preserve_timestamps": False}}},
            "x.toml: can.bus.options.preserve_timestamps",
        ),
        (
            {"sensor": {"wheel_speed_period_s": 0.0}},
            "x.toml: can.sensor.wheel_speed_period_s: 0.0 is out of range; allowed: [0.0001, 1.0]",
        ),
        ({"sensor": {"latency_s": "1ms"}}, "x.toml: can.sensor.latency_s: expected a number"),
        ({"sensor": {"noise": 1}}, "x.toml: can.sensor.noise: unknown field"),
        (
            {"controller": {"stuck_samples": 1}},
            "x.toml: can.controller.stuck_samples: 1 is out of range; allowed: [2, 10000]",
        ),
        ({"controller": {"stale_after_s": 0.5}}, "x.toml: can.controller.stale_after_s: 0.5"),
        (
            {"faults": {"drop_rate": 1.5}},
            "x.toml: can.faults.drop_rate: 1.5 is out of range; allowed: [0.0, 1.0]",
        ),
        ({"faults": {"drop_rate": math.nan}}, "x.toml: can.faults.drop_rate: nan is out of range"),
        (
            {"faults": {"messages": ["WHEEL_SPEED"]}},
            "x.toml: can.faults.messages: 'WHEEL_SPEED' is not a message of the DBC; allowed: [",
        ),
        (
            {"faults": {"start_s": 2.0, "end_s": 1.0}},
            "x.toml: can.faults.end_s: end_s (1.0) must be greater than start_s (2.0)",
        ),
        (
            {"faults": {"silence": [[1.0]]}},
            "x.toml: can.faults.silence: expected an array of [start_s, end_s] pairs",
        ),
        ({"faults": {"silence": [[2.0, 1.0]]}}, "x.toml: can.faults.silence[0]"),
        (
            {"faults": {"sensor": {"fm": {"mode": "stuck"}}}},
            "x.toml: can.faults.sensor.fm: unknown wheel; allowed: ['fl', 'fr', 'rl', 'rr']",
        ),
        (
            {"faults": {"sensor": {"fl": {"mode": "broken"}}}},
            "x.toml: can.faults.sensor.fl.mode: 'broken' is not allowed; allowed: ['stuck', 'dead']",
        ),
        (
            {"faults": {"sensor": {"fl": {"start_s": 1.0}}}},
            "x.toml: can.faults.sensor.fl.mode: missing",
        ),
        (
            {"controllers": {"fl": "nosuch"}},
            "can.controllers.fl.name: unknown controller 'nosuch'; allowed: [",
        ),
        (
            {"controllers": {"fl": {"name": "fixed_pressure", "params": {"pressure": 3}}}},
            "can.controllers.fl.params.pressure: unknown parameter",
        ),
        ({"controllers": {"fl": 3}}, "x.toml: can.controllers.fl: expected a controller name"),
        ({"log_file": "nofolder/x/can.asc"}, "x.toml: can.log_file: folder 'nofolder/x' does not"),
        ({"log_file": "can.xyz"}, "x.toml: can.log_file: 'can.xyz' has no CAN log suffix"),
        ({"log_file": "can"}, "allowed: ['.asc', '.blf'"),
        ({"log_file": "can.asc/"}, "x.toml: can.log_file: 'can.asc/' is not a file name"),
        ({"log_file": "x" * 300 + ".asc"}, "is too long (at most 255 bytes a name"),
        ({"bus": {"interface": "socketcan"}}, "x.toml: can.bus.channel: interface 'socketcan'"),
        (
            {"bus": {"options": {"receive_own_messages": True}}},
            "x.toml: can.bus.options.receive_own_messages: must be false",
        ),
        ({"bus": {"options": {"fd": True}}}, "x.toml: can.bus.options.fd: must be false"),
        ({"bus": {"options": {"x": 1}}}, "x.toml: can.bus.options.x: not an option of the virtual"),
    ],
)
def test_rejections_name_where_field_and_allowed(spec, needle):
    with pytest.raises(ScenarioError) as exc:
        validate(spec, where="x.toml: can")
    assert needle in str(exc.value), str(exc.value)


def test_truth_controllers_are_refused():
    from abs_mj import controllers

    truthy = [
        n for n, info in controllers.REGISTRY.items() if getattr(info.factory, "needs_truth", False)
    ]
    if not truthy:
        pytest.skip("no controller with needs_truth registered")
    with pytest.raises(ScenarioError, match="needs plant truth"):
        validate({"controllers": {"fl": truthy[0]}}, where="x: can")


def test_make_control_path_refuses_truth_controllers():
    from abs_mj import controllers

    name = next((n for n in ("oracle",) if n in controllers.REGISTRY), None)
    if name is None:
        pytest.skip("no oracle controller registered")
    with pytest.raises(
        ScenarioError, match="x.toml: can: the controller of wheel fl .* needs plant truth"
    ):
        can_bridge.make_control_path(
            config=validate({}),
            controllers=[controllers.make(name)] * 4,
            coordinator=None,
            wheels=("fl", "fr", "rl", "rr"),
            physics_dt_s=0.0005,
            nominal_radius_m=0.316,
            seed=0,
            where="x.toml: can",
        )


def test_periods_must_be_whole_physics_steps():
    sc = scenarios.load("split_mu_100")
    with pytest.raises(
        ScenarioError,
        match=r"scenario 'split_mu_100': can.sensor.wheel_speed_period_s: 0.0103 s "
        r"is not a whole number",
    ):
        build_path(sc, {"sensor": {"wheel_speed_period_s": 0.0103}})


def test_can_scenario_files_validate():
    from pathlib import Path

    files = sorted(Path(scenarios.FILES_DIR).glob("*_can*.toml"))
    assert files, "the CAN scenario files are in scenarios/files"
    for f in files:
        with f.open("rb") as fh:
            data = tomllib.load(fh)
        cfg = validate(data["can"], where=f"{f}: can")
        assert cfg.enabled
        scenarios.load(f.stem)  # the scenario itself loads


def test_api_surface():
    assert callable(can_bridge.validate) and callable(can_bridge.make_control_path)
    assert can_bridge.DBC_PATH.name == "abs_mj.dbc" and can_bridge.DBC_PATH.exists()


def test_log_file_suffixes_and_folders(tmp_path):
    assert validate({"log_file": str(tmp_path / "can.blf.gz")}).log_file.endswith(".gz")
    with pytest.raises(ScenarioError, match="is a folder"):
        (tmp_path / "d.asc").mkdir()
        validate({"log_file": str(tmp_path / "d.asc")})
    assert ".asc" in can_bridge.config.log_suffixes()


def test_a_bus_that_cannot_open_names_the_settings():
    """A device missing on this machine fails when the bus opens, as a ScenarioError naming the
    file and the settings (never python-can's own exception)."""
    from abs_mj.can_bridge.bus import open_bus, resolve_config

    cfg = validate(
        {"bus": {"interface": "socketcan", "channel": "nosuchcan9"}}, where="x.toml: can"
    )
    bus_cfg = resolve_config(cfg.bus, channel=None)
    with pytest.raises(ScenarioError) as exc:
        open_bus(bus_cfg, role="test")
    msg = str(exc.value)
    assert msg.startswith("x.toml: can.bus: cannot open interface 'socketcan'"), msg
    assert "nosuchcan9" in msg and len(msg) < 400
