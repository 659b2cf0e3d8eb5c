"""Strict data inputs: every refused input gives one short line that names the file, the line and the column."""

import os
import stat

import numpy as np
import pytest

import jaxprop as jp
from jaxprop.data import DataFileError

FOURIER = "k,A_T,B_T,A_Q,B_Q\n"
TABLE = "J,K_T,K_Q\n"
THRUSTER = "n,v_a,T\n10,0,5\n"

# (file text, words the message must contain, line, column). Read by jaxprop.data.read (the kind from the header).
BAD_INPUTS = [
    # Harmonic numbers: a bounded maximum, refused before anything is sized by k.
    (FOURIER + "0,1,0,1,0\n1000000000,1,0,1,0\n", ["harmonic k = 1000000000 exceeds the maximum k = 200"], 3, "k"),
    (FOURIER + "0,1,0,1,0\n100000,1,0,1,0\n", ["harmonic k = 100000 exceeds the maximum k = 200"], 3, "k"),
    (FOURIER + "0,1,0,1,0\n150,1,0,1,0\n", ["missing harmonics k = 1, 2,", "(149 in all)"], None, "k"),
    # ASCII numerals only (Python's float() takes all of these).
    (TABLE + "0,0.4,0.06\n1_000,0.3,0.05\n", ["not a number: '1_000'", "'_' digit separators"], 3, "J"),
    (TABLE + "0,0.4,0.06\n\u0661,0.3,0.05\n", ["not a number: '\u0661'", "only ASCII digits"], 3, "J"),
    (TABLE + "0,0.4,0.06\n0.5,\u0660.\u0663,0.05\n", ["only ASCII digits"], 3, "K_T"),
    (TABLE + "0,0.4,0.06\n0.5,\uff10.3,0.05\n", ["only ASCII digits"], 3, "K_T"),
    (TABLE + "0,0.4,nan\n", ["must be finite", "'nan'"], 2, "K_Q"),
    (TABLE + "0,1e999,0.06\n", ["must be finite", "beyond the float range"], 2, "K_T"),
    (TABLE + "0,0x1p-2,0.06\n", ["not a number: '0x1p-2'"], 2, "K_T"),
    # Metadata values: finite, in a documented plausible range, ASCII.
    ("# pitch_ratio: -2\n" + TABLE + "0,0.4,0.06\n", ["'pitch_ratio' must lie in 0.1..3 P/D", "got -2"], 1, None),
    ("# note\n# pitch_ratio: 30\n" + TABLE + "0,0.4,0.06\n", ["'pitch_ratio' must lie in 0.1..3"], 2, None),
    ("# pitch_ratio: 1_0\n" + TABLE + "0,0.4,0.06\n", ["metadata 'pitch_ratio'", "'_' digit separators"], 1, None),
    ("# pitch_ratio: nan\n" + TABLE + "0,0.4,0.06\n", ["metadata 'pitch_ratio'", "must be finite"], 1, None),
    ("# area_ratio: 5\n" + TABLE + "0,0.4,0.06\n", ["'area_ratio' must lie in 0.1..2 A_E/A_0"], 1, None),
    ("# blades: 4.5\n" + TABLE + "0,0.4,0.06\n", ["'blades' must be a whole number"], 1, None),
    ("# blades: 40\n" + TABLE + "0,0.4,0.06\n", ["'blades' must lie in 1..12"], 1, None),
    ("# diameter: 1e9\n# rho: 1000\n" + THRUSTER, ["'diameter' must lie in 0.005..20 m"], 1, None),
    ("# diameter: 0.1\n# rho: 0\n" + THRUSTER, ["'rho' must lie in 500..2000 kg/m^3"], 2, None),
    ("# diameter: 0.1\n# rho: 1000\n# handedness: up\n" + THRUSTER, ["'handedness' must be right or left"], 3, None),
    ("# diameter: 0.1\n# diameter: 0.2\n# rho: 1000\n" + THRUSTER, ["'diameter' is given twice", "line 1"], 2, None),
    # Near-miss column names, at the header's true line.
    ("# one\n# two\nJ,kt,K_Q\n0,0.4,0.06\n", ["unknown column 'kt'; did you mean 'K_T'?"], 3, "kt"),
    ("beta,C_T,C_Q\n0,0.3,0.06\n", ["unknown column 'beta'; did you mean 'beta_deg'?"], 1, "beta"),
    ("# x\nk,A_T,B_T,A_Q,bq\n0,1,0,1,0\n", ["unknown column 'bq'; did you mean 'B_Q'?"], 2, "bq"),
    # Delimiters and decimal commas, named.
    ("J;K_T;K_Q\n0;0,4;0,06\n", ["fields are separated by ';'", "',' separated CSV with '.' decimals"], 1, None),
    ("# c\nJ\tK_T\tK_Q\n0\t0.4\t0.06\n", ["fields are separated by tabs"], 2, None),
    ("J K_T K_Q\n0 0.4 0.06\n", ["fields are separated by spaces"], 1, None),
    (TABLE + "0,0.4,0.06\n0,5,0,3,0,05\n", ["expected 3 cells", "found 6", "decimal commas?"], 3, None),
    (TABLE + "0,0.4,0.06\n0.5;0.3;0.05\n", ["fields are separated by ';'"], 3, None),
    # True header line numbers everywhere.
    ("# a\n# b\nk,A_T,B_T,A_Q\n0,1,0,1\n", ["missing column"], 3, "B_Q"),
    ("# a\n\nx,y\n1,2\n", ["match no known kind"], 3, None),
    ("# a\nJ,K_T,K_T\n0,1,1\n", ["appears twice in the header"], 2, "K_T"),
    ("# a\nJ,,K_Q\n0,1,1\n", ["empty column name"], 2, None),
    ("# a\nJ,K_T,K_Q\n", ["no data rows"], 2, None),
    # Tables: each J once.
    (TABLE + "0,0.4,0.06\n0.5,0.3,0.05\n0.5,0.2,0.04\n", ["J = 0.5 appears twice (lines 3 and 4)"], 4, "J"),
]


@pytest.mark.parametrize(("text", "words", "line", "column"), BAD_INPUTS)
def test_bad_input_gives_one_short_line(tmp_path, text, words, line, column):
    path = tmp_path / "input.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(DataFileError) as info:
        jp.data.read(path)
    message = str(info.value)
    for word in words:
        assert word in message
    assert message.startswith(str(path))
    assert (info.value.line, info.value.column) == (line, column)
    # One short line: the 689 kB message of `k = 100000` must not come back.
    assert "\n" not in message and len(message) < 300 + len(str(path))


def test_good_inputs_still_read(tmp_path):
    # Signs, exponents, '.5', '-0', blank lines, CRLF line ends and metadata at the limits are numbers as before.
    path = tmp_path / "ok.csv"
    path.write_bytes(b"# pitch_ratio: 3\r\n# blades: 12\r\nJ,K_T,K_Q\r\n\r\n0,+4e-1,.06\r\n0.5,-0,6E-2\r\n")
    table = jp.data.read(path)
    assert np.array_equal(table.k_t, [0.4, 0.0]) and np.array_equal(table.k_q, [0.06, 0.06])
    assert table.metadata["pitch_ratio"] == 3.0 and table.metadata["blades"] == 12


def test_symlink_to_a_device_is_refused_without_reading(tmp_path):
    # A `.csv` symlink to /dev/zero gave MemoryError: the resolved file must be a regular file.
    link = tmp_path / "zero.csv"
    link.symlink_to("/dev/zero")
    for call in (jp.data.read, jp.data.checksum, jp.data.file_kind):
        with pytest.raises(DataFileError, match="not a regular file"):
            call(link)


def test_fifo_is_refused_without_blocking(tmp_path):
    # O_NONBLOCK: opening a FIFO with no writer returns at once, and it is then refused.
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    with pytest.raises(DataFileError, match="not a regular file"):
        jp.data.read(fifo)


def test_directory_and_missing_file(tmp_path):
    folder = tmp_path / "folder.csv"
    folder.mkdir()
    with pytest.raises(DataFileError, match="is a directory"):
        jp.data.read(folder)
    with pytest.raises(DataFileError, match="no such file"):
        jp.data.read(tmp_path / "absent.csv")
    dangling = tmp_path / "dangling.csv"
    dangling.symlink_to(tmp_path / "nowhere.csv")
    with pytest.raises(DataFileError, match="no such file"):
        jp.data.read(dangling)


def test_file_size_cap(tmp_path):
    # A sparse file one byte over the documented 64 MiB cap: refused from its size, before it is read.
    assert jp.data.MAX_FILE_BYTES == 64 * 2**20
    big = tmp_path / "big.csv"
    with open(big, "wb") as f:
        f.truncate(jp.data.MAX_FILE_BYTES + 1)
    with pytest.raises(DataFileError, match=f"has {jp.data.MAX_FILE_BYTES + 1} bytes, more than the 64 MiB"):
        jp.data.read(big)
    # Exactly at the cap it is read (and then refused for what it holds, not for its size).
    with open(big, "r+b") as f:
        f.truncate(jp.data.MAX_FILE_BYTES)
    with pytest.raises(DataFileError) as info:
        jp.data.read(big)
    assert "MiB" not in str(info.value)


def test_symlink_to_a_regular_file_is_followed(tmp_path):
    target = tmp_path / "table.csv"
    target.write_text(TABLE + "0,0.4,0.06\n")
    link = tmp_path / "link.csv"
    link.symlink_to(target)
    assert jp.data.read(link).k_t[0] == 0.4
    assert jp.data.checksum(link) == jp.data.checksum(target)
