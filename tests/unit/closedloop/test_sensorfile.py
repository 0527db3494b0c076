"""Sensor files: the defaults written whole, read back; errors name the key and the file."""

from __future__ import annotations

from pathlib import Path

import pytest

from uv_casadi import InputError
from uv_casadi.closedloop import (
    Sensor,
    SensorSuite,
    load_sensors,
    resolve_sensors,
    sensors_from_toml,
    sensors_to_toml,
)


def test_defaults_round_trip() -> None:
    text = sensors_to_toml()
    assert text.count("[sensors.") == 5
    assert "deg" in text  # the angles' noises also in degrees, in comments
    assert sensors_from_toml(text) == SensorSuite.default()


def test_any_suite_round_trips(tmp_path: Path) -> None:
    suite = SensorSuite({
        "dvl_aft": Sensor("dvl", rate=4.0, noise=(0.01, 0.02, 0.03), dropout=0.1,
                          lever_arm=(-0.4, 0.0, 0.1)),
        "truth": Sensor("state", rate=10.0, noise=0.0),
    })  # fmt: skip
    path = tmp_path / "sensors.toml"
    path.write_text(sensors_to_toml(suite))
    assert load_sensors(path) == suite
    assert resolve_sensors(path) == suite
    assert resolve_sensors(str(path)) == suite


def test_kind_defaults_to_the_table_name_and_optional_keys_to_zero() -> None:
    suite = sensors_from_toml("[sensors.depth]\nrate = 2.0\nnoise = 0.05\n")
    assert suite["depth"] == Sensor("depth", rate=2.0, noise=0.05)


@pytest.mark.parametrize(
    ("text", "argument"),
    [
        ("[sensors.dvl]\nrate = 5.0\nnoise = 0.01\nspeed = 3\n", "[sensors.dvl].speed"),
        ("[sensors.dvl]\nnoise = 0.01\n", "[sensors.dvl].rate"),
        ("[sensors.dvl]\nrate = 5.0\n", "[sensors.dvl].noise"),
        ("[sensors.dvl]\nrate = -5.0\nnoise = 0.01\n", "[sensors.dvl].rate"),
        ("[sensors.aft]\nrate = 5.0\nnoise = 0.01\n", "[sensors.aft].kind"),
        ('[sensors.aft]\nkind = "sonar"\nrate = 5.0\nnoise = 0.01\n', "[sensors.aft].kind"),
        ("[sensors.gyro]\nrate = 5.0\nnoise = [0.01, 0.02]\n", "[sensors.gyro].noise"),
        ("[sensors.dvl]\nrate = 5.0\nnoise = 0.01\ndropout = 1.5\n", "[sensors.dvl].dropout"),
        ("[sensor.dvl]\nrate = 5.0\nnoise = 0.01\n", "[sensor]"),
        ("[sensors]\n", "[sensors]"),
        ("[sensors.dvl\n", "text"),
    ],
)
def test_errors_name_the_key(text: str, argument: str) -> None:
    with pytest.raises(InputError) as err:
        sensors_from_toml(text, "s.toml")
    assert err.value.argument == argument
    assert err.value.source == "s.toml"


def test_resolve_sensors_names() -> None:
    assert resolve_sensors(None) == SensorSuite.default()
    assert resolve_sensors("default") == SensorSuite.default()
    assert resolve_sensors("perfect") == SensorSuite.perfect()
    with pytest.raises(InputError) as err:
        resolve_sensors("no-such-file.toml")
    assert err.value.argument == "path"
    with pytest.raises(InputError) as err:
        resolve_sensors(3)  # type: ignore[arg-type]
    assert err.value.argument == "sensors"
