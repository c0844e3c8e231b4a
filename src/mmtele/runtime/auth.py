"""The link's key: every frame carries a message authentication code under it.

**The tag.** A frame on the link is the wire frame (:mod:`mmtele.runtime.wire`) or a handshake
message (:mod:`mmtele.runtime.handshake`) followed by ``TAG_SIZE`` bytes::

    tag = BLAKE2b-128(message; key)

BLAKE2b in its keyed mode, a message authentication code by design (RFC 7693, section 2.9), from
the standard library's :mod:`hashlib`, with a 128-bit output; the check compares in constant time
(:func:`hmac.compare_digest`). The sides' link threads add the tag as a frame leaves and check it
as one arrives, before the frame can reach a side's compiled loop; a frame without a tag is
``unauthenticated``, one whose tag does not match ``bad_mac``, and both are counted with the
receiver's other reasons.

**The key** is 32 random bytes (:func:`secrets.token_bytes`) that the deployment holds: ``mmtele
keygen FILE`` writes one as hex, readable by its owner only, and ``--key-file FILE`` gives it to
each side and to the relay. A key file that is missing, readable by others, or not 64 hex digits
is refused with :class:`KeyFileError` before anything starts.

**By default** a side with no ``--key-file`` uses its user's own key,
``$XDG_CONFIG_HOME/mmtele/link.key`` (``~/.config/mmtele/link.key``), created on first use with
mode 600 in a folder of mode 700 (:func:`user_key`): two sides run by one user agree, and no other
user's process can tag a frame either will take. That key never leaves the machine, so such a side
listens and connects on loopback only (:func:`deny_beyond_loopback`); two machines share a key
made with ``mmtele keygen`` and given with ``--key-file``.

**Without a key** (``--no-key``, said so in one line when the side starts) the frames carry a tag
under a fixed, public key: it catches corruption as a checksum would and nothing more, since
anyone can compute it. Such a side is loopback only, and ``--take-over`` is refused on it (the
robot side honours a take-over only under a key).

Why keyed BLAKE2b rather than HMAC-SHA256: both are in the standard library and both are sound
MACs, but on this project's machines :func:`hmac.digest` costs 5 us a frame (OpenSSL sets up
its MAC context anew on every call, 3.7 us even from a copied context), against 1.1 us for
BLAKE2b from a copied keyed state; at 1 kHz on two threads the difference is most of the
10 us a tick may spend on authentication (``benchmarks/live_auth.py``).
"""

from __future__ import annotations

import hashlib
import hmac
import ipaddress
import os
import secrets
import stat
from collections.abc import Sequence
from pathlib import Path

from mmtele.errors import MmteleError

TAG_SIZE = 16
KEY_BYTES = 32
PUBLIC_KEY = b"mmtele: no key, integrity only"
"""The tag key of a side run without a key: anyone can compute its tags."""
PERSON = b"mmtele link v3"
"""BLAKE2b's personalisation: a tag made for this link is no tag anywhere else."""


class KeyFileError(MmteleError):
    """A key file that is missing, unreadable, readable by others or malformed."""


class ExposedError(MmteleError):
    """A side without a key asked to listen or connect beyond loopback."""


def keygen(path: Path, force: bool = False) -> Path:
    """Write a fresh key to ``path`` (owner read/write only); refuses to overwrite one unless
    ``force``."""
    if path.exists() and not force:
        raise KeyFileError(f"{str(path)!r} exists; pass --force to replace the key it holds")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="ascii") as f:
        f.write(secrets.token_bytes(KEY_BYTES).hex() + "\n")
    os.replace(tmp, path)
    return path


KEY_FILE_MAX = 4096
"""The largest key file read [bytes]: a key is 64 hex digits and a newline."""


def load_key(path: Path) -> bytes:
    """The key in ``path``: a regular file of at most :data:`KEY_FILE_MAX` bytes, checked
    before a byte is read (``/dev/zero`` would be read until memory ran out, a FIFO would wait
    for a writer for ever), opened without following it to a FIFO and read no further than
    that."""
    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"key file {str(path)!r} is not a regular file")
        if st.st_size > KEY_FILE_MAX:
            raise KeyFileError(f"key file {str(path)!r} is {st.st_size} bytes; a key file holds "
                               f"{2 * KEY_BYTES} hex digits")
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as f:
            text = f.read(KEY_FILE_MAX + 1).decode("ascii").strip()
    except FileNotFoundError:
        raise KeyFileError(f"key file {str(path)!r} not found (make one with: mmtele keygen "
                           f"{path})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise KeyFileError(f"cannot read key file {str(path)!r}: {exc}") from None
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise KeyFileError(f"key file {str(path)!r} is readable by others "
                           f"(mode {stat.S_IMODE(st.st_mode):o}); chmod 600 it")
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b""
    if len(key) != KEY_BYTES:
        raise KeyFileError(f"key file {str(path)!r} does not hold {2 * KEY_BYTES} hex digits")
    return key


USER_KEY = Path("mmtele") / "link.key"
"""The per-user key, under the user's configuration folder (:func:`user_key_file`)."""


def user_key_file() -> Path:
    """``$XDG_CONFIG_HOME/mmtele/link.key``, or ``~/.config/mmtele/link.key`` when it is unset
    (the XDG base directory rule)."""
    base = os.environ.get("XDG_CONFIG_HOME") or ""
    root = Path(base) if os.path.isabs(base) else Path.home() / ".config"
    return root / USER_KEY


def user_key() -> tuple[bytes, Path, bool]:
    """The user's own key, its file, and whether it was created now. Created with
    :func:`secrets.token_bytes` under a private name and linked into place, so that two sides
    starting at once agree on one key (the second finds the first's and reads it)."""
    path = user_key_file()
    created = False
    if not path.exists():
        try:
            path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            try:
                with os.fdopen(fd, "w", encoding="ascii") as f:
                    f.write(secrets.token_bytes(KEY_BYTES).hex() + "\n")
                try:
                    os.link(tmp, path)
                    created = True
                except FileExistsError:
                    pass  # another side made it first: that one is the key
            finally:
                tmp.unlink(missing_ok=True)
        except OSError as exc:
            raise KeyFileError(f"cannot create your link key {str(path)!r}: {exc.strerror}; give "
                               "one with --key-file FILE (mmtele keygen FILE)") from None
    return load_key(path), path, created


class Tagger:
    """Adds and checks the tags of one key (None: the public key, no authentication)."""

    def __init__(self, key: bytes | None) -> None:
        self.keyed = key is not None
        self._keyed = hashlib.blake2b(key=PUBLIC_KEY if key is None else key,
                                      digest_size=TAG_SIZE, person=PERSON)

    def tag(self, message: bytes) -> bytes:
        h = self._keyed.copy()  # the keyed state, set up once
        h.update(message)
        return h.digest()

    def seal(self, message: bytes) -> bytes:
        """``message`` with its tag."""
        return message + self.tag(message)

    def open(self, data: bytes) -> bytes | None:
        """The message of ``data`` if its tag is good, else None."""
        if len(data) <= TAG_SIZE:
            return None
        message, tag = data[:-TAG_SIZE], data[-TAG_SIZE:]
        return message if hmac.compare_digest(self.tag(message), tag) else None


def _host(endpoint: str) -> str | None:
    """The host of a Zenoh locator (``tcp/1.2.3.4:7447``, ``tls/[::1]:7447#iface=lo``); None
    for a locator with no network host (``unixsock-stream/path``)."""
    proto, _, rest = endpoint.partition("/")
    if proto.startswith("unix"):
        return None
    rest = rest.split("#", 1)[0].split("?", 1)[0]
    if rest.startswith("["):
        return rest[1:rest.find("]")]
    return rest.rsplit(":", 1)[0]


def is_loopback(endpoint: str) -> bool:
    """Whether ``endpoint`` stays on this machine."""
    host = _host(endpoint)
    if host is None:
        return True
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a name: it may resolve anywhere


def deny_beyond_loopback(listen: Sequence[str], connect: Sequence[str], shared: bool) -> None:
    """Without a shared key (``--key-file``), refuse any endpoint beyond loopback, in one
    line."""
    if shared:
        return
    for e in (*listen, *connect):
        if not is_loopback(e):
            raise ExposedError(f"{e} is beyond loopback and no key is set with --key-file: a "
                               "peer elsewhere needs a key both machines hold; make one with "
                               "'mmtele keygen FILE' and give it to every process with "
                               "--key-file FILE")
