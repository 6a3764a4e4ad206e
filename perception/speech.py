"""Offline speech to text: pocketsphinx constrained by a JSGF grammar of the command vocabulary.

The grammar is generated from :mod:`perception.command`'s vocabulary and the house's room names,
so the recogniser can only hear sentences the parser understands: with it, word accuracy on
synthesised commands is far above that of the free language model (measured: DESIGN.md).
Audio is 16-bit PCM WAV at any common rate, mono or stereo; it is mixed down, resampled to
16 kHz and padded with half a second of silence at both ends (recognition drops the last
word without it).

Reference: Huggins-Daines et al., "PocketSphinx: a free, real-time continuous speech
recognition system for hand-held devices", ICASSP 2006; the JSGF specification (W3C note,
2000).
"""

from __future__ import annotations

import wave
from collections.abc import Iterable, Mapping
from math import gcd
from pathlib import Path
from typing import Any

import numpy as np

from perception.command import (
    ARTICLES,
    FRESHNESS,
    HUES,
    OBJECTS,
    POLITENESS,
    REQUESTS,
    ROOM_PREPOSITIONS,
    SHAPES,
    SIZES,
    TONES,
    WITH_PHRASES,
    words_of,
)

SAMPLE_RATE_HZ = 16000
PAD_S = 0.5
CHUNK_BYTES = 4096
WEIGHT_ME = 4
SLOW_FRAME_RATE = 120
"""Frames per second of the fallback decoder (the model's own rate is 100)."""
SILENCE_RMS = 1e-3
"""Below this RMS (full scale 1.0) a clip holds no speech."""

EXTRA_PRONUNCIATIONS = {
    "unripe": "AH N R AY P",
    "banana(2)": "B AH N AA N AH",
    "bananas(2)": "B AH N AA N AH Z",
}
"""Words missing from the CMU dictionary that ships with pocketsphinx, and British variants
("banAHna", so that a British voice's banana is heard as one)."""


COMPOUNDS = tuple(p for p in (*REQUESTS, *POLITENESS) if len(words_of(p)) > 1)
"""Phrases decoded as one dictionary word ("bring_me", "could_you"): their pronunciations
joined, so the search cannot end a word inside them (it would hear "give me" as
"get me")."""


class AudioError(ValueError):
    """Audio that cannot be transcribed; the message says what is wrong with it."""


def _alternatives(phrases: Iterable[str], joiner: str = " ") -> str:
    return " | ".join(sorted({joiner.join(words_of(p)) for p in phrases if words_of(p)}))


def compound_words(text: str) -> str:
    """``text`` with every phrase of :data:`COMPOUNDS` written as the grammar's one word."""
    words = words_of(text)
    out: list[str] = []
    i = 0
    while i < len(words):
        for phrase in COMPOUNDS:
            n = len(words_of(phrase))
            if words[i:i + n] == words_of(phrase):
                out.append("_".join(words[i:i + n]))
                i += n
                break
        else:
            out.append(words[i])
            i += 1
    return " ".join(out)


def command_grammar(rooms: Iterable[str]) -> str:
    """The JSGF grammar of the commands, for these room names and aliases.

    The description's words sit in fixed slots (freshness, size, colour, shape, object,
    with-phrase) rather than in a free list: a free list of attributes lets the decoder
    trade one short word for another.
    """
    objects = [*OBJECTS, *(k + "s" for k in OBJECTS)]
    rules = [
        "#JSGF V1.0;",
        "grammar robot_command;",
        f"<polite> = {_alternatives(POLITENESS, '_')};",
        # Prefer the "... me" forms: without the weight, "bring me an orange" is heard as
        # "bring the orange".
        "<request> = " + " | ".join(f"/{WEIGHT_ME if r.endswith('_me') else 1}/ {r}"
                                    for r in _alternatives(REQUESTS, "_").split(" | ")) + ";",
        f"<article> = {_alternatives(ARTICLES)};",
        f"<fresh> = {_alternatives(FRESHNESS)};",
        f"<size> = {_alternatives(SIZES)};",
        f"<tone> = {_alternatives(TONES)};",
        f"<hue> = {_alternatives(HUES)};",
        "<colour> = [<tone>] <hue> [and <hue>];",
        f"<shape> = {_alternatives(SHAPES)};",
        f"<object> = {_alternatives(objects)};",
        f"<with> = with ({_alternatives(WITH_PHRASES)});",
        f"<room> = {_alternatives(rooms)};",
        f"<where> = ({_alternatives(ROOM_PREPOSITIONS)}) [the] <room>;",
        # Size and shape may come on either side of freshness and colour:
        # "a small rotten apple", "a rotten small apple", "the curved green banana".
        # "a bright orange": a strong tone alone before the fruit that is also a colour
        # (with every tone allowed there, the decoder hears "pale" before plain oranges).
        "<description> = [<size>] [<fresh>] [<fresh>] [<size>] [<shape>]"
        " ([<colour>] [<shape>] <object> | (bright | deep | vivid) (orange | oranges))"
        " [<with>];",
        "public <command> = [<polite>] <request> [<article>] <description> <where> [please];",
    ]
    return "\n".join(rules) + "\n"


MAX_AUDIO_S = 30.0
"""Longer recordings are refused before recognition (DESIGN.md, "Precise meanings")."""


def read_wav(path: Path) -> np.ndarray:
    """A WAV file as 16 kHz mono int16, padded with silence at both ends.

    Raises:
        AudioError: Missing, not a WAV, not 16-bit PCM, cut off mid-sample, longer than
            :data:`MAX_AUDIO_S`, empty, or silence only.
    """
    if not path.is_file():
        raise AudioError(f"{path}: no such audio file")
    try:
        with wave.open(str(path), "rb") as w:
            channels, width, rate = w.getnchannels(), w.getsampwidth(), w.getframerate()
            if rate > 0 and w.getnframes() / rate > MAX_AUDIO_S:
                raise AudioError(f"{path}: {w.getnframes() / rate:.0f} s of audio; a command "
                                 f"is at most {MAX_AUDIO_S:.0f} s")
            frames = w.readframes(w.getnframes())
    except (wave.Error, EOFError) as e:
        why = f" ({e})" if str(e) else ""
        raise AudioError(f"{path}: not a readable WAV file{why}; give 16-bit PCM WAV") from e
    if width != 2:
        raise AudioError(f"{path}: {8 * width}-bit samples; give 16-bit PCM WAV "
                         "(e.g. `sox in.wav -b 16 out.wav`)")
    if not 8000 <= rate <= 192000:
        raise AudioError(f"{path}: sample rate {rate} Hz; allowed 8000..192000")
    if len(frames) % (width * channels):
        raise AudioError(f"{path}: the file ends in the middle of a sample (cut off?); "
                         "record or copy it again")
    samples = np.frombuffer(frames, dtype="<i2").astype(np.float32) / 32768.0
    if samples.size < channels:
        raise AudioError(f"{path}: the file holds no audio")
    mono = samples[: samples.size // channels * channels].reshape(-1, channels).mean(axis=1)
    if float(np.sqrt(np.mean(mono**2))) < SILENCE_RMS:
        raise AudioError(f"{path}: silence only ({mono.size / rate:.1f} s); record the command "
                         "again")
    if rate != SAMPLE_RATE_HZ:
        from scipy.signal import resample_poly

        g = gcd(rate, SAMPLE_RATE_HZ)
        mono = resample_poly(mono, SAMPLE_RATE_HZ // g, rate // g).astype(np.float32)
    pad = np.zeros(int(PAD_S * SAMPLE_RATE_HZ), np.float32)
    padded = np.concatenate([pad, mono, pad])
    return np.clip(np.round(padded * 32767.0), -32768, 32767).astype(np.int16)


class Transcriber:
    """Speech to text for commands; build once per process (it loads the acoustic model).

    Args:
        rooms: Every room name and alias the grammar should accept (or a mapping whose
            keys are those).
    """

    def __init__(self, rooms: Iterable[str] | Mapping[str, str]) -> None:
        self.grammar = command_grammar(list(rooms))
        self._decoder = self._make_decoder()
        self._initial_cmn = self._decoder.get_cmn(False)
        self._slow: tuple[Any, str] | None = None

    def _make_decoder(self, **config: Any) -> Any:
        from pocketsphinx import Decoder

        decoder = Decoder(lm=None, samprate=SAMPLE_RATE_HZ, loglevel="FATAL", **config)
        for word, phones in EXTRA_PRONUNCIATIONS.items():
            if decoder.lookup_word(word) is None:
                decoder.add_word(word, phones, False)
        for phrase in COMPOUNDS:
            phones = " ".join(decoder.lookup_word(w) for w in words_of(phrase))
            decoder.add_word("_".join(words_of(phrase)), phones, False)
        decoder.add_jsgf_string("command", self.grammar)
        decoder.activate_search("command")
        return decoder

    @staticmethod
    def _decode(decoder: Any, data: bytes) -> str:
        decoder.start_utt()
        # Fed as a stream, in chunks: given the whole clip at once (full_utt) the decoder
        # drops the first and last words of a command.
        for i in range(0, len(data), CHUNK_BYTES):
            decoder.process_raw(data[i:i + CHUNK_BYTES], False, False)
        decoder.end_utt()
        hyp = decoder.hyp()
        return "" if hyp is None else str(hyp.hypstr)

    @classmethod
    def _two_pass(cls, decoder: Any, initial_cmn: str, data: bytes) -> str:
        decoder.set_cmn(initial_cmn)
        cls._decode(decoder, data)
        decoder.set_cmn(decoder.get_cmn(True))
        return cls._decode(decoder, data)

    def grammatical(self, text: str) -> bool:
        """Whether ``text`` is a whole sentence of the grammar (not a best partial path)."""
        return bool(text) and bool(self._decoder.get_fsg().accept(compound_words(text)))

    def transcribe_samples(self, samples: np.ndarray) -> str:
        """Text of 16 kHz mono int16 samples ('' if nothing in the grammar matched).

        Two passes: the first estimates this clip's cepstral mean, the second decodes with
        it. Each clip starts from the model's initial mean, so results do not depend on the
        clips decoded before it.

        When the search ends outside the grammar (the decoder then returns its best
        partial path: in fast speech the last room word can be lost, "... from the"), the
        clip is decoded again at :data:`SLOW_FRAME_RATE` frames a second, which gives each
        phone more frames than its three-state model's minimum, and that text is kept if
        it is a whole sentence. A clip whose first text is a sentence of the grammar is
        never decoded again.
        """
        data = np.ascontiguousarray(samples, dtype=np.int16).tobytes()
        text = self._two_pass(self._decoder, self._initial_cmn, data)
        if not self.grammatical(text):
            if self._slow is None:
                slow = self._make_decoder(frate=SLOW_FRAME_RATE)
                self._slow = slow, slow.get_cmn(False)
            again = self._two_pass(*self._slow, data)
            if self.grammatical(again):
                text = again
        return text.replace("_", " ")

    def transcribe(self, path: Path) -> str:
        """Text of a WAV file.

        Raises:
            AudioError: If the audio is unusable or nothing in it matched the grammar.
        """
        text = self.transcribe_samples(read_wav(path))
        if not text:
            raise AudioError(f"{path}: heard no command; speak e.g. 'get me a red apple from "
                             "the kitchen'")
        return text
