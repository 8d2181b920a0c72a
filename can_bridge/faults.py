"""Fault injection on the wire (``[can.faults]``): what happens to each frame a node sends.

The injector sits between a node's encoder and the bus. For every frame it decides, in this order
and with one seeded ``numpy.random.Generator`` (so a run is reproducible and two runs with the same
seed inject the same faults):

1. bus silence (``silence`` windows): the frame is lost, whatever its identifier;
2. for the chosen ``messages`` only: a burst in progress drops it; within ``[start_s, end_s)`` a
   new burst (``burst_rate``, ``burst_frames`` frames of that message) or ``drop_rate`` may;
3. corruption of a frame that is sent: a repeated COUNTER (``counter_repeat_rate``; decided before
   encoding, the checksum is then valid), a wrong CHECKSUM (``checksum_error_rate``), a wrong length
   (``wrong_length_rate``: the payload truncated or padded with random bytes);
4. extra delay: ``extra_latency_s`` plus uniform jitter in ``[0, jitter_s]``.

A dropped frame has still used its COUNTER value, so receivers see the gap as a counter jump.
Frames with identifiers that are not in the DBC are generated at ``unknown_id_rate_hz``.
Wheel-speed sensor faults (``[can.faults.sensor.<wheel>]``) act in the sensor node instead.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from abs_mj.can_bridge.config import FaultSettings


@dataclass
class Fate:
    """What the injector decided for one frame."""

    drop: str = ""
    """"" (sent), "silence", "burst" or "drop"."""
    repeat_counter: bool = False
    checksum_offset: int = 0
    length: int | None = None
    """None: the DBC length; else the wrong length to send."""
    delay_s: float = 0.0


class FaultInjector:
    def __init__(
        self, settings: FaultSettings, *, rng: np.random.Generator, known_ids: frozenset[int]
    ) -> None:
        self.s = settings
        self.rng = rng
        self._known = known_ids
        self._unknown_pool = np.array(
            [i for i in range(0x800) if i not in known_ids], dtype=np.int64
        )
        self._burst_left: dict[str, int] = {}
        self.injected: Counter[str] = Counter()
        self._next_unknown_t: float | None = None

    def silent(self, t_s: float) -> bool:
        return any(a <= t_s < b for a, b in self.s.silence)

    def before_encode(self, name: str, t_s: float) -> Fate:
        """Decide the fate of the next frame of ``name`` sent at ``t_s``."""
        s = self.s
        fate = Fate()
        if s.silence and self.silent(t_s):
            fate.drop = "silence"
            self.injected["silenced"] += 1
            return fate
        if s.messages and name not in s.messages:
            return fate
        rng = self.rng
        left = self._burst_left.get(name, 0)
        if left > 0:  # a burst begun inside [start_s, end_s) runs to its end
            self._burst_left[name] = left - 1
            fate.drop = "burst"
        elif not s.start_s <= t_s < s.end_s:
            return fate
        elif s.burst_rate and rng.random() < s.burst_rate:
            self._burst_left[name] = s.burst_frames - 1
            fate.drop = "burst"
            self.injected["bursts"] += 1
        elif s.drop_rate and rng.random() < s.drop_rate:
            fate.drop = "drop"
        if fate.drop:
            self.injected["dropped" if fate.drop == "drop" else "burst_dropped"] += 1
            return fate
        if s.counter_repeat_rate and rng.random() < s.counter_repeat_rate:
            fate.repeat_counter = True
            self.injected["counter_repeat"] += 1
        if s.checksum_error_rate and rng.random() < s.checksum_error_rate:
            fate.checksum_offset = int(rng.integers(1, 256))
            self.injected["checksum"] += 1
        if s.wrong_length_rate and rng.random() < s.wrong_length_rate:
            fate.length = -1  # resolved in corrupt_length (needs the DBC length)
            self.injected["wrong_length"] += 1
        if s.extra_latency_s or s.jitter_s:
            fate.delay_s = s.extra_latency_s + (
                float(rng.random()) * s.jitter_s if s.jitter_s else 0.0
            )
            self.injected["delayed"] += 1
        return fate

    def corrupt_length(self, data: bytes) -> bytes:
        """The payload with a wrong length: truncated or padded (random bytes), 0..8 bytes."""
        n = len(data)
        choices = [m for m in range(0, 9) if m != n]
        m = int(choices[int(self.rng.integers(0, len(choices)))])
        if m < n:
            return data[:m]
        return data + bytes(int(b) for b in self.rng.integers(0, 256, size=m - n))

    def unknown_due(self, t_s: float) -> bool:
        """True when :meth:`unknown_frames` at ``t_s`` would return frames (it changes nothing)."""
        s = self.s
        if not s.unknown_id_rate_hz or not (s.start_s <= t_s < s.end_s):
            return False
        return self._next_unknown_t is None or self._next_unknown_t <= t_s + 1e-12

    def unknown_frames(self, t_s: float) -> list[tuple[int, bytes]]:
        """Frames with identifiers not in the DBC due by ``t_s`` (at ``unknown_id_rate_hz``)."""
        s = self.s
        if not s.unknown_id_rate_hz or not (s.start_s <= t_s < s.end_s):
            return []
        if self._next_unknown_t is None:
            self._next_unknown_t = max(t_s, s.start_s)
        out = []
        period = 1.0 / s.unknown_id_rate_hz
        while self._next_unknown_t <= t_s + 1e-12:
            self._next_unknown_t += period
            ident = int(self._unknown_pool[int(self.rng.integers(0, len(self._unknown_pool)))])
            length = int(self.rng.integers(0, 9))
            out.append((ident, bytes(int(b) for b in self.rng.integers(0, 256, size=length))))
            self.injected["unknown_id"] += 1
        return out
