"""A key file is checked before it is read: its type and its size, then at most a few bytes.

``--key-file /dev/zero`` read until a ``MemoryError``; a FIFO waited for a writer for ever.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from mmtele.runtime.auth import KEY_BYTES, KeyFileError, keygen, load_key


def test_a_device_a_fifo_and_a_large_file_are_refused_before_a_read(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    big = tmp_path / "big"
    big.write_bytes(b"0" * 10_000)
    big.chmod(0o600)
    for path, says in ((Path("/dev/zero"), "not a regular file"),
                       (fifo, "not a regular file"), (big, "10000 bytes")):
        with pytest.raises(KeyFileError, match=says):
            load_key(path)  # returns at once: a read of either would never end


def test_a_good_key_file_still_loads(tmp_path: Path) -> None:
    assert len(load_key(keygen(tmp_path / "k"))) == KEY_BYTES


def test_the_cli_says_it_in_one_line(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "mmtele.cli", "robot", "--duration", "1",
                          "--key-file", "/dev/zero"], capture_output=True, text=True,
                         timeout=120, check=False)
    assert out.returncode != 0
    assert "Traceback" not in out.stderr and "not a regular file" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
