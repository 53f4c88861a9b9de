"""Reading the files a user names: a regular file of bounded size, or a clear error.

Shared by the command line and the batch engine (which reads a library's programs on the
client), below both.
"""

from __future__ import annotations

import os
import stat

from pkmcheck.errors import InputFileError

__all__ = ["MAX_INPUT_BYTES", "read_input"]

#: Largest input file read, bytes: far beyond real programs (the 1,000,000-line benchmark
#: is 22 MB; the service takes 64 MiB) and within this machine's memory once interpreted
#: (about 250 bytes a line).
MAX_INPUT_BYTES = 1 << 30

#: What a file that is not regular is, by the type bits of its mode.
_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO"),
    (stat.S_ISSOCK, "a socket"),
)


def read_input(path: str, option: str = "FILE", max_bytes: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of an input file: a regular file of at most ``max_bytes``.

    A device (``/dev/zero``), a FIFO or a directory is refused before anything is read:
    one has no end, the other may never be written to, and reading either until memory
    runs out is what a user would least expect.

    Raises
    ------
    InputFileError
        Naming ``option`` and the file if it cannot be read, is not a regular file, or
        holds more than ``max_bytes``.
    """
    try:
        # O_NONBLOCK: opening a FIFO that nobody writes to would wait for ever.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise InputFileError(option, path, f"cannot read it: {exc.strerror}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = next((name for test, name in _KINDS if test(mode)), "not a regular file")
        raise InputFileError(option, path, f"is {kind}; expected a regular file (a "
                             "G-code program saved to disk)")
    os.set_blocking(fd, True)
    with os.fdopen(fd, "rb") as file:
        try:
            data = file.read(max_bytes + 1)  # + 1: a file that grows while it is read
        except OSError as exc:
            raise InputFileError(option, path, f"cannot read it: {exc.strerror}") from None
    if len(data) > max_bytes:
        raise InputFileError(option, path, f"holds more than {max_bytes:,} bytes, the most "
                             "an input file may have")
    return data
