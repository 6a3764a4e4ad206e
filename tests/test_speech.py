"""Speech to text: the grammar, WAV reading and its errors, and synthesised commands."""

import re
import shutil
import subprocess
import wave

import numpy as np
import pytest

from perception.command import parse_command, words_of
from perception.speech import (
    COMPOUNDS,
    SAMPLE_RATE_HZ,
    AudioError,
    Transcriber,
    command_grammar,
    compound_words,
    read_wav,
)
from sim_world.house import DEFAULT_HOUSE

ROOMS = DEFAULT_HOUSE.room_aliases
espeak = pytest.mark.skipif(shutil.which("espeak-ng") is None,
                            reason="needs Debian's espeak-ng (make venv installs it)")


def _write_wav(path, samples, rate, channels=1, width=2):
    with wave.open(str(path), "wb") as w:
        w.setnchannels(channels)
        w.setsampwidth(width)
        w.setframerate(rate)
        w.writeframes(samples.tobytes())
    return path


def _say(text, path, voice="en-us", rate=150):
    subprocess.run(["espeak-ng", "-v", voice, "-s", str(rate), "-w", str(path), text],
                   check=True, capture_output=True)
    return path


@pytest.fixture(scope="module")
def transcriber():
    return Transcriber(ROOMS)


def test_the_grammar_names_every_room_and_object():
    grammar = command_grammar(ROOMS)
    for name in [*ROOMS, "apple", "banana", "orange", "greenish tinge", "throw_away"]:
        assert name in grammar
    assert grammar.startswith("#JSGF V1.0;")


def test_every_grammar_word_has_a_pronunciation(transcriber):
    decoder = transcriber._decoder
    words = {w for line in transcriber.grammar.splitlines()[2:]
             for w in re.findall(r"[a-z][a-z_-]*", line.split("=", 1)[1].split("//")[0])}
    missing = [w for w in words if decoder.lookup_word(w) is None]
    assert missing == []
    assert "bring_me" in words and "could_you" in words


def test_compound_phrases_are_one_word_pronounced_as_their_words(transcriber):
    assert compound_words("Could you bring me the apple, please") == \
        "could_you bring_me the apple please"
    assert compound_words("bring the apple") == "bring the apple"
    decoder = transcriber._decoder
    for phrase in COMPOUNDS:
        joined = " ".join(decoder.lookup_word(w) for w in words_of(phrase))
        assert decoder.lookup_word("_".join(words_of(phrase))) == joined


def test_only_whole_sentences_of_the_grammar_are_grammatical(transcriber):
    assert transcriber.grammatical("could you bring me the yellow banana in the hall please")
    assert not transcriber.grammatical("get me a reddish banana from the")
    assert not transcriber.grammatical("")


def test_stereo_44k_is_mixed_down_resampled_and_padded(tmp_path):
    t = np.arange(44100) / 44100.0
    tone = (0.3 * np.sin(2 * np.pi * 440 * t) * 32767).astype("<i2")
    stereo = np.stack([tone, tone], axis=1)
    samples = read_wav(_write_wav(tmp_path / "s.wav", stereo, 44100, channels=2))
    assert samples.dtype == np.int16
    # One second of audio plus half a second of silence at both ends, at 16 kHz.
    assert abs(len(samples) - 2 * SAMPLE_RATE_HZ) <= 2
    assert np.all(samples[:SAMPLE_RATE_HZ // 2 - 10] == 0)
    assert abs(int(np.abs(samples).max()) - 0.3 * 32767) < 0.02 * 32767


@pytest.mark.parametrize(("make", "message"), [
    (lambda p: p / "missing.wav", "no such audio file"),
    (lambda p: (p / "text.wav").write_text("hello") and p / "text.wav",
     "not a readable WAV file"),
    (lambda p: _write_wav(p / "empty.wav", np.zeros(0, "<i2"), 16000), "holds no audio"),
    (lambda p: _write_wav(p / "quiet.wav", np.zeros(16000, "<i2"), 16000), "silence only"),
    (lambda p: _write_wav(p / "8bit.wav", np.full(1000, 128, np.uint8), 16000, width=1),
     "8-bit samples; give 16-bit PCM"),
])
def test_bad_audio_is_a_one_line_error(tmp_path, make, message):
    with pytest.raises(AudioError, match=message) as caught:
        read_wav(make(tmp_path))
    assert "\n" not in str(caught.value)


@espeak
@pytest.mark.parametrize(("text", "voice", "rate"), [
    ("get me a fresh ripe orange from the kitchen", "en-us", 150),
    ("could you bring the yellow banana in the living room please", "en-gb", 130),
    ("fetch me a fresh red round apple from hall", "en-gb", 170),
    # "give me" was heard as "get me" before the request phrases became one word each.
    ("give me the fresh orange in the kitchen", "en-us", 150),
    # The first search loses "bedroom" and ends outside the grammar; the slower frame
    # rate's decode hears it.
    ("get me a reddish banana from the bedroom", "en-gb", 170),
])
def test_synthesised_commands_are_heard_and_parsed(transcriber, tmp_path, text, voice, rate):
    heard = transcriber.transcribe(_say(text, tmp_path / "c.wav", voice, rate))
    assert words_of(heard) == words_of(text)
    heard_command, said_command = parse_command(heard, ROOMS), parse_command(text, ROOMS)
    assert (heard_command.room, heard_command.description) == (said_command.room,
                                                                said_command.description)


@espeak
def test_results_do_not_depend_on_what_was_heard_before(transcriber, tmp_path):
    a = _say("get me a reddish banana from the bedroom", tmp_path / "a.wav", "en-us", 130)
    b = _say("throw away rotten orange from the kitchen", tmp_path / "b.wav", "en-gb", 170)
    first = transcriber.transcribe(a)
    transcriber.transcribe(b)
    assert transcriber.transcribe(a) == first


def test_the_hear_command_reports_bad_audio_in_one_line(tmp_path, capsys):
    from executive.cli import main

    assert main(["hear", str(tmp_path / "none.wav")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no such audio file" in err
