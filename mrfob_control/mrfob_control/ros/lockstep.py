"""The lockstep driver: a node computes step k once every input of step k is in.

Lockstep runs on simulation time t_k = k T: every message carries the index k of its stamp
(:class:`~mrfob_control.ros.timing.StepClock`), so the result depends on the messages, never
on when they arrive. :class:`LockstepDriver` is what every node does with them: it keeps each
input by step until all the inputs a step needs are in, runs the node's step once for it (in
order, never twice), and answers a repeated input of the step it ran last with that step's
reply again (a peer re-sends when it waited too long: a lost message costs time, never a
different result). What a step computes, and what its reply is, belongs to the node.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable
from typing import Any

__all__ = ['LastReply', 'LockstepDriver']


class LastReply:
    """The reply to the last request, for answering a repeated request identically."""

    def __init__(self) -> None:
        self.step = -1  # step index of the last request answered
        self.reply: Any = None

    def set(self, k: int, reply: Any) -> None:
        """Remember ``reply`` as the answer to step k."""
        self.step, self.reply = k, reply

    def is_repeat(self, k: int) -> bool:
        """Whether step k is the last one answered (a re-sent request)."""
        return k == self.step and self.reply is not None


class LockstepDriver:
    """Run ``step(k, inputs)`` once the inputs named in ``needs`` are in for step k.

    ``inputs`` maps each name to its value for step k (optional inputs that came too);
    ``step`` returns the step's reply. A repeated input of the last step run calls
    ``answer(name, value, reply)`` with that reply instead. Steps run in order from ``first``.
    """

    def __init__(self, needs: Iterable[Hashable], step: Callable[[int, dict], Any],
                 answer: Callable[[Hashable, Any, Any], None] | None = None,
                 first: int = 0) -> None:
        self.needs = frozenset(needs)
        self._step = step
        self._answer = answer
        self.last = LastReply()
        self.last.step = first - 1
        self._slots: dict[int, dict] = {}

    @property
    def next_step(self) -> int:
        """Index of the next step to run."""
        return self.last.step + 1

    def pending(self, k: int) -> dict:
        """Return the inputs of step k received so far (empty if none)."""
        return self._slots.get(k, {})

    def offer(self, name: Hashable, k: int, value: Any) -> bool:
        """Take input ``name`` of step k; run the steps it completes; False if it is dropped.

        An input of a step already run is dropped, except one of the last step, which is
        answered again (if the node gave an ``answer``).
        """
        last = self.last
        if k <= last.step:
            if k == last.step and self._answer is not None and last.reply is not None:
                self._answer(name, value, last.reply)
            return False
        slot = self._slots.get(k)
        if slot is None:
            slot = self._slots[k] = {}
        slot[name] = value
        self.run()
        return True

    def run(self) -> None:
        """Run every step whose inputs are complete, in order."""
        slots = self._slots
        while True:
            k = self.last.step + 1
            slot = slots.get(k)
            if slot is None or not self.needs.issubset(slot):
                return
            del slots[k]
            self.last.set(k, self._step(k, slot))

    def drop_until(self, k: int) -> None:
        """Skip ahead: step k is the next to run (inputs of earlier steps are dropped)."""
        for old in [s for s in self._slots if s < k]:
            del self._slots[old]
        if k - 1 > self.last.step:
            self.last.set(k - 1, None)
