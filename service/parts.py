"""The answer and its picture in one response: a ``multipart/mixed`` body (RFC 2046
§5.1.3), what ``/v1/plot`` and ``/v1/fit`` send to ``Accept: multipart/mixed``
(:func:`.negotiation.wants_parts`).

The page asks for it so that a program is uploaded, interpreted and checked (or placed)
once for its report and its picture, not once for each.
"""

from __future__ import annotations

import secrets
from collections.abc import Sequence

__all__ = ["MULTIPART_MIXED", "multipart_mixed"]

MULTIPART_MIXED = "multipart/mixed"


def multipart_mixed(parts: Sequence[tuple[str, bytes]]) -> tuple[bytes, str]:
    """The body of ``parts`` (``(media type, bytes)`` each, in order) and its media type
    with the boundary: each part with its ``Content-Type`` and ``Content-Length``, the
    boundary drawn at random until it occurs in none of them."""
    while True:
        boundary = "pkmcheck-" + secrets.token_hex(12)
        delimiter = b"--" + boundary.encode()
        if not any(delimiter in body for _, body in parts):
            break
    out = bytearray()
    for media, body in parts:
        out += (delimiter + b"\r\nContent-Type: " + media.encode()
                + b"\r\nContent-Length: " + str(len(body)).encode() + b"\r\n\r\n")
        out += body
        out += b"\r\n"
    out += delimiter + b"--\r\n"
    return bytes(out), f'{MULTIPART_MIXED}; boundary="{boundary}"'
