"""The session handshake: one operator per robot, fresh nonces, and each side's clock offset.

Three authenticated messages (each followed by its tag, :mod:`mmtele.runtime.auth`) on the same
keys as the frames, through the relay if one runs::

    operator -> robot   HELLO    op_id, n_o, t1                 (t1: operator's clock)
    robot -> operator   WELCOME  op_id, n_o, n_r, t1, t2        (t2: robot's clock)
    operator -> robot   CONFIRM  op_id, n_o, n_r, t2, t3        (t3: operator's, on WELCOME)
    robot -> operator   BUSY     op_id, n_o, n_r = its operator (a second operator refused)

``n_o`` and ``n_r`` are fresh 64-bit nonces (:func:`secrets.randbits`); the session is
``sid = SHA-256("mmtele session" | n_o | n_r)[:8]``, and every frame of the session carries it in
its header, under the tag. A frame recorded in an earlier session carries another ``sid`` and is
refused (``other_session``); one recorded in this session is refused by its sequence number.

**Clock offsets**, each side from its own round trip (the midpoint rule, as NTP)::

    operator:  offset_o = (t1 + t3) / 2 - t2,    uncertainty u_o = (t3 - t1) / 2
    robot:     offset_r = (t2 + t4) / 2 - t3,    uncertainty u_r = (t4 - t2) / 2

(``t4``: the robot's clock on CONFIRM). A side takes the peer's stamps into its own clock by adding
its offset, and refuses a frame stamped more than ``clock_tolerance + u`` ahead (``future``).

**One operator.** The robot side answers a HELLO with WELCOME when it has no operator, when the
HELLO is from its own operator (the same ``op_id``: one that lost the robot's frames and asks
again), when its operator has been silent longer than the link timeout, or when the HELLO asks to
take over (``--take-over``, honoured under a key only); else with BUSY, which names the operator
that drives it. It adopts a session only on a CONFIRM that matches a
WELCOME it sent; a take-over and a refusal are logged and counted.

**The operator side** sends HELLO every ``RETRY`` seconds until a WELCOME answers it, and again
whenever the robot side's frames have been missing for the link timeout (a robot side that
restarted) once both loops should run (``quiet_until``: a second after the agreed start); it
repeats CONFIRM until the first frame of the session arrives. Each side says within a second
when it hears nothing of its peer (:class:`Guard.warnings`).
"""

from __future__ import annotations

import hashlib
import secrets
import struct
import sys
import threading
import time
from abc import ABC, abstractmethod
from collections import Counter, OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mmtele.channel.receiver import R_BAD_MAC, R_SESSION, R_UNAUTHENTICATED, RX_COUNTS
from mmtele.runtime.auth import TAG_SIZE, Tagger
from mmtele.runtime.wire import FIELDS, MAGIC, frame_size

HS_MAGIC = b"MH"
HS_VERSION = 1
HELLO, WELCOME, CONFIRM, BUSY = 1, 2, 3, 4
MESSAGE_NAMES = {HELLO: "hello", WELCOME: "welcome", CONFIRM: "confirm", BUSY: "busy"}
FLAG_TAKE_OVER = 1
_MSG = struct.Struct("<2sBBB3xQQQddd")  # magic, version, type, flags, op_id, n_o, n_r, t1, t2, t3
RETRY = 0.1
"""Seconds between a HELLO (or CONFIRM) and its repetition while unanswered."""
WARN_AFTER = 1.0
"""Seconds of silence from the peer before a side says so."""
MAX_PENDING = 16
MAX_WARNINGS = 100
"""Warnings a summary keeps (each is printed when it happens)."""


def session_id(n_o: int, n_r: int) -> int:
    """The session the nonces ``n_o``, ``n_r`` make (never 0, which means none)."""
    h = hashlib.sha256(b"mmtele session" + struct.pack("<QQ", n_o, n_r)).digest()
    return int.from_bytes(h[:8], "little") or 1


@dataclass(frozen=True)
class Message:
    kind: int
    flags: int
    op_id: int
    n_o: int
    n_r: int
    t1: float
    t2: float
    t3: float

    def pack(self) -> bytes:
        return _MSG.pack(HS_MAGIC, HS_VERSION, self.kind, self.flags, self.op_id, self.n_o,
                         self.n_r, self.t1, self.t2, self.t3)


def parse(msg: bytes) -> Message | None:
    """The handshake message in ``msg`` (its tag already checked), or None."""
    if len(msg) != _MSG.size:
        return None
    magic, version, kind, flags, op_id, n_o, n_r, t1, t2, t3 = _MSG.unpack(msg)
    if magic != HS_MAGIC or version != HS_VERSION or kind not in MESSAGE_NAMES:
        return None
    return Message(kind, flags, op_id, n_o, n_r, t1, t2, t3)


def _log(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class Guard(ABC):
    """One side's end of the handshake and the gate of its frames. ``side`` is the live side
    (:mod:`mmtele.runtime.sides`): its inbox, receiver and :meth:`agree`. ``put`` sends bytes on
    the side's own key. Frames arrive through :meth:`on_frame` (the link's thread) and leave
    through :meth:`send` (the outbox's thread)."""

    role = ""

    def __init__(self, side: Any, tagger: Tagger, put: Callable[[bytes], None],
                 timeout: float, clock: Callable[[], float] = time.time,
                 log: Callable[[str], None] = _log) -> None:
        self.side, self.tagger, self.put = side, tagger, put
        self.timeout = timeout
        self.clock, self.log = clock, log
        self.lock = threading.Lock()
        self.counts: Counter[str] = Counter()
        self.warnings: list[str] = []
        self._session = 0
        self._sid = b""  # the session's 8 bytes as a frame carries them
        self.inbox = side.inbox
        self.sessions = 0  # sessions agreed
        self.peer_seen = False
        self.heard_at = -float("inf")  # the peer's newest frame of the session [s, perf_counter]
        self.waiting_first = False  # the session's first frame has yet to arrive
        self.silence_said_in_session = False
        self.quiet_until = -float("inf")  # the peer's silence counts from then on (its start)
        self.started = clock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def session(self) -> int:
        """The session agreed (0: none)."""
        return self._session

    @session.setter
    def session(self, sid: int) -> None:
        self._session = sid
        self._sid = sid.to_bytes(8, "little") if sid else b""
        self.waiting_first = sid != 0

    def silent(self) -> float:
        """Seconds since the peer's newest frame of the session."""
        return time.perf_counter() - self.heard_at

    # -- frames in and out
    def on_frame(self, arrival: float, data: bytes) -> None:
        """A frame that arrived at ``arrival`` [s, perf_counter]: its tag checked, a handshake
        message handled, a frame of the session into the side's inbox; anything else counted."""
        msg = self.tagger.open(data)
        if msg is not None and msg[4:12] == self._sid and msg[:2] == MAGIC:  # the common case
            self.heard_at = arrival
            if self.waiting_first:
                self.on_session_frame()
            self.inbox.push(arrival, msg)
            return
        rx_i = self.side.rx.rx_i
        if msg is None:
            plain = (len(data) > 3 and data[:2] == MAGIC and data[3] in FIELDS
                     and len(data) == frame_size(data[3])) or \
                (data[:2] == HS_MAGIC and len(data) == _MSG.size)  # a frame with no tag
            rx_i[RX_COUNTS + (R_UNAUTHENTICATED if plain else R_BAD_MAC) - 1] += 1
            return
        if msg[:2] == HS_MAGIC:
            m = parse(msg)
            if m is None:
                self.counts["malformed"] += 1
                return
            with self.lock:
                self.counts[f"{MESSAGE_NAMES[m.kind]}_received"] += 1
                self.on_message(m)
            return
        if self.session == 0:  # no session agreed yet: nothing to take
            rx_i[RX_COUNTS + R_SESSION - 1] += 1
            return
        self.inbox.push(arrival, msg)  # the compiled receiver refuses it, and counts why

    def send(self, frame: bytes) -> None:
        self.put(self.tagger.seal(frame))

    def _say(self, m: Message) -> None:
        self.counts[f"{MESSAGE_NAMES[m.kind]}_sent"] += 1
        self.put(self.tagger.seal(m.pack()))

    def _warn(self, line: str) -> None:
        if len(self.warnings) < MAX_WARNINGS:
            self.warnings.append(line)
        self.log(f"mmtele {self.role}: {line}")

    def _watch_peer(self, peer: str) -> None:
        """Say when the peer of an agreed session falls silent for ``WARN_AFTER``, and when it is
        back."""
        quiet = self.silent()
        if self.session != 0 and not self.silence_said_in_session and quiet > WARN_AFTER:
            self.silence_said_in_session = True
            self._warn(f"nothing from the {peer} side for {quiet:.1f} s")
        elif self.silence_said_in_session and quiet < WARN_AFTER:
            self.silence_said_in_session = False
            self._warn(f"the {peer} side is heard again")

    # -- what each side does
    @abstractmethod
    def on_message(self, m: Message) -> None:
        """A handshake message whose tag is good (under the guard's lock)."""

    def on_session_frame(self) -> None:
        """The peer's first frame of a session has arrived."""
        self.waiting_first = False

    @abstractmethod
    def poll(self, now: float) -> None:
        """Every ``RETRY`` seconds from the guard's thread (under the guard's lock)."""

    # -- the guard's thread
    def start(self) -> Guard:
        self._thread = threading.Thread(target=self._run, name=f"mmtele-{self.role}-handshake",
                                        daemon=True)
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(RETRY):
            with self.lock:
                self.poll(self.clock())

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def summary(self) -> dict[str, Any]:
        return {"keyed": self.tagger.keyed, "session": self.session,
                "sessions_agreed": self.sessions, "peer_seen": self.peer_seen,
                "handshake": dict(sorted(self.counts.items())), "warnings": list(self.warnings)}


class OperatorGuard(Guard):
    """The operator side's end: asks for a session, measures its clock offset, asks again when
    the robot side goes silent."""

    role = "operator"

    def __init__(self, *args: Any, take_over: bool = False, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.op_id = secrets.randbits(64)
        self.take_over = take_over
        self.pending: OrderedDict[int, float] = OrderedDict()  # n_o -> t1
        self.confirm: Message | None = None  # repeated until the session's first frame
        self.last_hello = -float("inf")
        self.busy_said = False
        self.refused_by: int | None = None  # the operator BUSY named
        self.silence_said = False

    def _hello(self, now: float) -> None:
        n_o = secrets.randbits(64)
        self.pending[n_o] = now
        while len(self.pending) > MAX_PENDING:
            self.pending.popitem(last=False)
        self.last_hello = now
        self._say(Message(HELLO, FLAG_TAKE_OVER if self.take_over else 0, self.op_id, n_o, 0,
                          now, 0.0, 0.0))

    def poll(self, now: float) -> None:
        wants = self.session == 0 or (now > self.quiet_until and self.silent() > self.timeout)
        if wants and now - self.last_hello >= RETRY:
            self._hello(now)
        if self.confirm is not None:
            self._say(self.confirm)
        if not self.peer_seen and not self.silence_said and now - self.started > WARN_AFTER:
            self.silence_said = True
            self._warn(f"no robot side answers (nothing heard for {now - self.started:.1f} s)")
        if now > self.quiet_until:
            self._watch_peer("robot")

    def on_message(self, m: Message) -> None:
        if m.op_id != self.op_id or m.n_o not in self.pending:
            self.counts["stale"] += 1  # an answer to another operator, or a replayed one
            return
        if m.kind == BUSY:
            self.peer_seen = True
            self.counts["refused_busy"] += 1
            self.refused_by = m.n_r
            if not self.busy_said:
                self.busy_said = True
                self._warn(self.refusal())
            return
        if m.kind != WELCOME:
            self.counts["unexpected"] += 1
            return
        t3 = self.clock()
        t1 = self.pending[m.n_o]
        self.pending.clear()
        sid = session_id(m.n_o, m.n_r)
        # CONFIRM leaves before the side sends in the session: the tick's thread sends a frame
        # of it as soon as agree() returns, and the robot side counts a frame that comes before
        # its session as one of another (other_session)
        self.confirm = Message(CONFIRM, FLAG_TAKE_OVER if self.take_over else 0, self.op_id,
                               m.n_o, m.n_r, 0.0, m.t2, t3)
        self._say(self.confirm)
        self.side.agree(sid, offset=(t1 + t3) / 2.0 - m.t2, uncertainty=(t3 - t1) / 2.0)
        self.session = sid
        self.sessions += 1
        self.peer_seen = True
        self.heard_at = time.perf_counter()

    def on_session_frame(self) -> None:
        super().on_session_frame()
        self.confirm = None

    def refusal(self) -> str:
        """What the robot side's BUSY said, and what to do about it."""
        return (f"the robot side has another operator ({self.refused_by or 0:016x}) and refused "
                f"this one ({self.op_id:016x}) {self.counts['refused_busy']} times; run with "
                "--take-over to take the robot from it")


COOKIE_LIFE = 2.0
"""How long a WELCOME's cookie stays good [s, the robot side's clock]: a CONFIRM must follow
within it (an operator answers within a round trip)."""
WELCOME_GAP = 0.5 * RETRY
"""The least time between two WELCOMEs to one operator id [s]: an operator asks every ``RETRY``
seconds, so a faster stream of its HELLOs is a replay."""
MAX_OPERATORS = 4096
"""Operator ids whose newest HELLO the robot side remembers (the oldest forgotten first)."""


class RobotGuard(Guard):
    """The robot side's end: one operator at a time.

    **HELLO floods.** A HELLO is answered at most once: per operator id the robot side keeps the
    newest HELLO's ``t1`` (the operator's clock, which only grows) and answers only a later one,
    and no sooner than :data:`WELCOME_GAP` after the last WELCOME to that id; a replayed or too
    frequent HELLO is counted (``hello_replayed``, ``welcome_rate_limited``) and not answered. And
    a WELCOME leaves no state behind to be flushed: its ``n_r`` is a cookie,
    ``BLAKE2b-64(op_id | n_o | t2 | take_over; secret)`` under a secret drawn when the side starts
    (DTLS's stateless HelloVerifyRequest, RFC 6347 section 4.2.1), recomputed when the CONFIRM
    comes back within :data:`COOKIE_LIFE`. A CONFIRM is taken once (``confirm_reused``)."""

    role = "robot"

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.op_id: int | None = None
        self._cookie = hashlib.blake2b(key=secrets.token_bytes(32), digest_size=8,
                                       person=b"mmtele cookie")
        self.newest_hello: OrderedDict[int, tuple[float, float]] = OrderedDict()  # id: t1, sent
        self.confirmed: OrderedDict[int, float] = OrderedDict()  # n_o -> t2, within the life
        self.busy_logged = -float("inf")
        self.silence_said = False

    def cookie(self, op_id: int, n_o: int, t2: float, take_over: bool) -> int:
        """The ``n_r`` a WELCOME carries for this HELLO at ``t2``."""
        h = self._cookie.copy()
        h.update(struct.pack("<QQd?", op_id, n_o, t2, take_over))
        return int.from_bytes(h.digest(), "little")

    def _fresh_hello(self, m: Message, now: float) -> bool:
        """Whether to answer this HELLO: later than the newest from its operator, and not
        sooner than the gap after the last answer; remembers it."""
        seen = self.newest_hello.get(m.op_id)
        if seen is not None and m.t1 <= seen[0]:
            self.counts["hello_replayed"] += 1
            return False
        if seen is not None and now - seen[1] < WELCOME_GAP:
            self.counts["welcome_rate_limited"] += 1
            return False
        self.newest_hello[m.op_id] = (m.t1, now)
        self.newest_hello.move_to_end(m.op_id)
        while len(self.newest_hello) > MAX_OPERATORS:
            self.newest_hello.popitem(last=False)
        return True

    def _free_for(self, op_id: int, take_over: bool, now: float) -> bool:
        # a take-over only under a key: without one any local process could ask for it
        return (self.op_id is None or op_id == self.op_id
                or (take_over and self.tagger.keyed) or self.silent() > self.timeout)

    def poll(self, now: float) -> None:
        if not self.peer_seen and not self.silence_said and now - self.started > WARN_AFTER:
            self.silence_said = True
            self._warn(f"no operator side has reached this robot side (nothing heard for "
                       f"{now - self.started:.1f} s)")
        if now > self.quiet_until:
            self._watch_peer("operator")

    def on_message(self, m: Message) -> None:
        now = self.clock()
        self.peer_seen = True
        take_over = bool(m.flags & FLAG_TAKE_OVER)
        if m.kind == HELLO:
            if not self._fresh_hello(m, now):
                return
            if not self._free_for(m.op_id, take_over, now):
                self.counts["second_operator_refused"] += 1
                if now - self.busy_logged > 1.0:
                    self.busy_logged = now
                    self._warn(f"refused a second operator ({m.op_id:016x}): operator "
                               f"{self.op_id:016x} drives this robot side")
                self._say(Message(BUSY, 0, m.op_id, m.n_o, self.op_id or 0, m.t1, now, 0.0))
                return
            n_r = self.cookie(m.op_id, m.n_o, now, take_over)
            self._say(Message(WELCOME, m.flags & FLAG_TAKE_OVER, m.op_id, m.n_o, n_r, m.t1, now,
                              0.0))
            return
        if m.kind != CONFIRM:
            self.counts["unexpected"] += 1
            return
        sid = session_id(m.n_o, m.n_r)
        if sid == self.session:
            self.counts["confirm_repeated"] += 1  # until the session's first frame arrives
            return
        if m.n_r != self.cookie(m.op_id, m.n_o, m.t2, take_over) or \
                not 0.0 <= now - m.t2 <= COOKIE_LIFE:
            self.counts["stale"] += 1  # not this side's WELCOME, or too old
            return
        if m.n_o in self.confirmed:
            self.counts["confirm_reused"] += 1
            return
        self.confirmed[m.n_o] = m.t2
        while self.confirmed and now - next(iter(self.confirmed.values())) > COOKIE_LIFE:
            self.confirmed.popitem(last=False)  # past its life a cookie fails anyway
        if not self._free_for(m.op_id, take_over, now):  # another operator won meanwhile
            self.counts["second_operator_refused"] += 1
            return
        before = self.op_id
        if before is not None and before != m.op_id:
            how = "--take-over" if take_over else f"its operator silent {self.silent():.2f} s"
            self.counts["taken_over"] += 1
            self._warn(f"operator {m.op_id:016x} took over from {before:016x} ({how})")
        sid = session_id(m.n_o, m.n_r)
        self.side.agree(sid, offset=(m.t2 + now) / 2.0 - m.t3, uncertainty=(now - m.t2) / 2.0)
        self.session = sid
        self.sessions += 1
        self.op_id = m.op_id
        self.heard_at = time.perf_counter()


__all__ = ["BUSY", "CONFIRM", "HELLO", "TAG_SIZE", "WELCOME", "Guard", "Message",
           "OperatorGuard", "RobotGuard", "parse", "session_id"]
