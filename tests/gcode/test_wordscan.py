"""The compiled word scan (``pkmcheck.gcode._wordscan``) against the numpy passes it
replaces where no C compiler was there at install time: the same plain lines, the same
break and the same words, bit for bit, on the corpus, on every width of number and on
random lines."""

from __future__ import annotations

import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pkmcheck.gcode import words as words_module
from pkmcheck.gcode.fast import Source
from tests.gcode.test_words import random_numbers, require_compiled
from tests.support.references import corpus_files


def both_scans(data: bytes, chunk: int) -> int:
    """Read ``data`` in chunks of ``chunk`` lines with both scans (through
    :func:`~pkmcheck.gcode.words.parse_words`, which reads a chunk again without its
    blanks where they break it) and assert the same result: which lines are plain and
    every plain line's words, bit for bit. Returns the number of plain lines compared."""
    require_compiled()
    compiled = words_module._compiled
    src = Source.from_bytes(data)
    compared = 0
    for k in range(0, src.nlines, chunk):
        last = min(src.nlines, k + chunk)
        args = (data, int(src.starts[k]), int(src.ends[last - 1]), src.starts[k:last])
        table, bad = words_module.parse_words(*args)
        try:
            words_module._compiled = None
            ref_table, ref_bad = words_module.parse_words(*args)
        finally:
            words_module._compiled = compiled
        np.testing.assert_array_equal(bad, ref_bad)
        good = ~bad
        assert table[good].tobytes() == ref_table[good].tobytes()  # NaN and -0.0 included
        compared += int(good.sum())
    return compared


def test_the_scans_agree_on_the_corpus() -> None:
    # 37 programs by others: CAM output with comments, controller samples with O-words,
    # expressions and parameters; each read in chunks of 64 lines (so that most chunks
    # start in the middle of things) and of 4096
    files = corpus_files()
    assert len(files) >= 37
    compared = 0
    for path in files:
        data = path.read_bytes()
        for chunk in (64, 4096):
            compared += both_scans(data, chunk)
    assert compared > 100_000  # most of the corpus is plain lines


_NUMBER = st.builds(
    lambda sign, digits, dot: sign + (
        digits if dot is None or "." in digits else digits[:dot] + "." + digits[dot:]),
    st.sampled_from(["", "", "", "-", "+"]),
    st.one_of(st.text(alphabet="0123456789", min_size=1, max_size=5),
              st.text(alphabet="0123456789", min_size=0, max_size=17),
              # G's values, and the widest numbers (15 and 16 digits)
              st.sampled_from(["0", "1", "2", "3", "01", "4", "38", "1" * 15, "9" * 16,
                              "1234567890.12345", "12345678901234.5"])),
    st.none() | st.integers(0, 17),
)
#: A word of the letters the scan reads, sometimes with blanks or a comment inside it.
_WORD = st.builds(
    lambda letter, number, gap: letter + gap + number,
    st.sampled_from(list("GGGXXXYYYZZIJKRFNNSgxyzn")),
    _NUMBER,
    st.sampled_from([""] * 6 + [" ", "\t", "(c)"]),
)
#: Blanks and comments, then what breaks a plain line (rarely).
_OTHER = st.sampled_from([" ", " ", "\t", "\r", "(a b)"] + ["(msg,x)", "(", ")", ";", "M3", "E1"])
_LINE = st.lists(st.one_of(*[_WORD] * 8, _OTHER), max_size=6).map("".join)


@settings(max_examples=500, deadline=None)
@given(st.lists(_LINE, min_size=1, max_size=40), st.integers(1, 50))
def test_the_scans_agree_on_random_lines(lines: list[str], chunk: int) -> None:
    # lines mostly of words (letters twice, N anywhere, G of any number, signs, dots and
    # digits in any count), with blanks, comments and stray characters
    both_scans("\n".join(lines).encode() + b"\n", chunk)


#: Numbers at the scan's edges: 16 characters and 15 digits (the widest read), one more
#: character or digit (left to the general path), G's values and others.
EDGES = ["1234567890.12345", "-123456789.12345", "-1234567890.12345", "+12345678901234.5",
         "123456789012345", "1234567890123456", "-123456789012345", ".123456789012345",
         "0", "1", "2", "3", "01", "3.0", "3.5", "4", "-1", "+2", ".", "+.", "1.2.3", "-0"]


def test_the_scans_agree_on_numbers_of_every_width() -> None:
    # each number twice on a plain line (N first, as it must be), the edge numbers too:
    # the plain lines' values are compared, the others' verdicts
    rng = np.random.default_rng(11)
    numbers = random_numbers(rng, 5000) + EDGES
    data = "".join(f"N{i} G1 X{v} Y{numbers[i - 1]}\n"
                   for i, v in enumerate(numbers)).encode()
    assert both_scans(data, 777) > 4500


def test_the_scans_agree_on_random_words() -> None:
    # 8,000 lines of 0 to 6 words: letters twice, N first or not, G of any value, edge
    # numbers, blanks inside words, comments after them, and now and then a character
    # that breaks the structure (all lines after it in the chunk go to the general path);
    # read in chunks of several sizes
    rng = random.Random(5)
    letters = list("GXYZIJKRFNSxyz")
    pool = random_numbers(np.random.default_rng(5), 5000) + EDGES * 10
    lines = []
    for _ in range(8_000):
        # distinct letters, and one of them twice now and then
        chosen = rng.sample(letters, rng.randrange(6))
        if chosen and rng.random() < 0.05:
            chosen.append(chosen[0])
        words = []
        for letter in chosen:
            gap = rng.choice(["", "", "", "", "", "", " ", "\t"])
            # G and N mostly with the values they take (G0-G3; N a line number)
            if letter in "Gg" and rng.random() < 0.9:
                number = rng.choice(["0", "1", "2", "3", "01", "+1", "2.0", "4", "38"])
            elif letter in "Nn" and rng.random() < 0.9:
                number = str(rng.randrange(10**6))
            else:
                number = rng.choice(pool)
            after = "(c)" if rng.random() < 0.03 else ""
            words.append(letter + gap + number + after)
        if rng.random() < 0.003:
            words.insert(rng.randrange(len(words) + 1),
                         rng.choice(["(", ")", ";", "M3", "(msg,x)", "#1", "X", "Y-"]))
        lines.append(rng.choice(["", " ", "\t"]).join(words))
    data = ("\n".join(lines) + "\n").encode()
    compared = sum(both_scans(data, chunk) for chunk in (7, 100, 4096))
    assert compared > 8_000


def test_the_compiled_scan_refuses_inputs_that_would_read_outside_its_buffers() -> None:
    # its contract is checked, not assumed: classes index a 64-entry table, and the line
    # starts bound every read (words.py never breaks either; another caller must not
    # make the scan read outside its buffers)
    require_compiled()
    from pkmcheck.gcode._wordscan import scan

    buf = words_module._PAD + b"X1\nM3\nX2\n"
    tables = (words_module._PAIR, words_module._LETTER_BYTES)

    def run(classes: np.ndarray | None, starts: list[int],
            class_table: bytes = words_module._CLASS) -> int:
        nl = len(starts)
        return scan(buf, classes, class_table, *tables, np.array(starts, dtype=np.int64),
                    np.full((11, nl + 1), np.nan), np.zeros(nl + 1, dtype=bool), -1, 9, 0)

    good = np.frombuffer(buf.translate(words_module._CLASS), dtype=np.uint8)
    assert run(good, [16, 19, 22]) == 1  # M3 breaks the structure on the second line
    assert run(None, [16, 19, 22]) == 1  # the classes from the table, byte by byte
    with pytest.raises(ValueError, match="class above 7"):
        run(None, [16, 19, 22], bytes([9]) * 256)
    with pytest.raises(ValueError, match="inconsistent sizes"):
        run(None, [16, 19, 22], words_module._CLASS[:255])
    with pytest.raises(ValueError, match="inconsistent sizes"):
        run(good[:-1], [16, 19, 22])
    with pytest.raises(ValueError, match="class above 7"):
        run(np.full(len(buf), 200, dtype=np.uint8), [16, 19, 22])
    with pytest.raises(ValueError, match="not ascending"):
        run(good, [19, 16, 22])
    with pytest.raises(ValueError, match="not ascending"):
        run(good, [16, 19, len(buf) + 1])
