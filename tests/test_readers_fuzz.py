"""Property tests of the readers of what users give: scenarios, commands and WAV files.

Random bytes and random structures never raise anything but the reader's own one-line error.
"""

import io
import wave

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from perception.command import CommandError, parse_command
from perception.speech import AudioError, read_wav
from sim_world.house import DEFAULT_HOUSE
from sim_world.scenario import ScenarioError, load_scenario, scenario_from_dict

FUZZ = settings(max_examples=60, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])

_SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**6, 10**6),
                     st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=12))
_VALUES = st.recursive(_SCALARS, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12)

_VALID = {
    "name": "fuzz", "seed": 3,
    "robot": {"start": [1.0, 1.0, 90.0]},
    "objects": [{"kind": "orange", "variant": "fresh", "room": "kitchen"},
                {"kind": "apple", "variant": "red", "room": "kitchen", "support": "table"}],
    "command": {"text": "bring me an orange from the kitchen"},
    "expect": {"target": 0},
}


def _one_line(error: Exception) -> None:
    assert str(error) and "\n" not in str(error)


@FUZZ
@given(st.dictionaries(st.sampled_from([*_VALID, "lighting", "extra"]), _VALUES, max_size=6))
def test_any_table_is_a_scenario_or_one_scenario_error(data):
    try:
        scenario_from_dict(data, "fuzz.toml", DEFAULT_HOUSE)
    except ScenarioError as e:
        _one_line(e)


@FUZZ
@given(key=st.sampled_from(["robot", "objects", "command", "expect", "seed", "name"]),
       inner=st.sampled_from(["start", "kind", "variant", "room", "support", "position",
                              "yaw", "text", "audio", "target"]),
       value=_VALUES)
def test_a_valid_scenario_with_one_value_changed_is_read_or_refused_in_one_line(key, inner,
                                                                                value):
    data = {k: (v.copy() if isinstance(v, dict) else list(v) if isinstance(v, list) else v)
            for k, v in _VALID.items()}
    if isinstance(data[key], dict):
        data[key] = {**data[key], inner: value}
    elif isinstance(data[key], list):
        data[key] = [{**data[key][0], inner: value}, data[key][1]]
    else:
        data[key] = value
    try:
        scenario_from_dict(data, "fuzz.toml", DEFAULT_HOUSE)
    except ScenarioError as e:
        _one_line(e)


@FUZZ
@given(st.binary(max_size=400))
def test_any_bytes_are_a_scenario_or_one_scenario_error(tmp_path_factory, blob):
    path = tmp_path_factory.mktemp("fuzz") / "s.toml"
    path.write_bytes(blob)
    try:
        load_scenario(path)
    except ScenarioError as e:
        _one_line(e)


@FUZZ
@given(st.text(max_size=200))
def test_any_text_is_a_command_or_one_command_error(text):
    try:
        command = parse_command(text, DEFAULT_HOUSE.room_aliases)
    except CommandError as e:
        _one_line(e)
    else:
        assert command.room in DEFAULT_HOUSE.room_names


def _wav(samples, rate=16000, width=2, channels=1):
    buffer = io.BytesIO()
    with wave.open(buffer, "wb") as w:
        w.setnchannels(channels)
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(samples)
    return buffer.getvalue()


@FUZZ
@given(head=st.booleans(), blob=st.binary(max_size=2000),
       cut=st.integers(0, 64), rate=st.sampled_from([8000, 16000, 44100, 4000]),
       width=st.sampled_from([1, 2, 3]), channels=st.sampled_from([1, 2]))
def test_any_bytes_are_audio_or_one_audio_error(tmp_path_factory, head, blob, cut, rate,
                                                width, channels):
    data = _wav(blob, rate, width, channels) if head else blob
    path = tmp_path_factory.mktemp("fuzz") / "a.wav"
    path.write_bytes(data[: max(0, len(data) - cut)])
    try:
        audio = read_wav(path)
    except AudioError as e:
        _one_line(e)
    else:
        assert audio.dtype == np.int16 and audio.ndim == 1


def test_a_key_with_a_newline_is_named_on_one_line():
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict({"robot": {"\n": None}}, "fuzz.toml")
    _one_line(caught.value)
    assert "robot.\\n" in str(caught.value)


def test_a_negative_seed_in_the_file_is_refused_in_one_line():
    with pytest.raises(ScenarioError, match="seed: is -1; allowed: 0 or more") as caught:
        scenario_from_dict({"seed": -1}, "fuzz.toml")
    _one_line(caught.value)
