"""Results remembered by the identity of the trajectories they came from.

Trajectories are never changed once built, so a pure function of some
trajectories (and plain numbers) may be remembered by their ids. In a run,
many robots ask the same question of the same trajectory in a round (the two
robots of a pair want the same separating lines; every robot near one robot
asks where that robot will be). An entry keeps its trajectories alive, so
their ids cannot be reused while it lasts; the oldest entry goes first.
Answers are shared: callers must not change them. The objects must compare
by identity (as ``Trajectory`` does).
"""

from __future__ import annotations

from typing import Any, Callable


class IdentityMemo:
    def __init__(self, size: int = 4096):
        self.size = size
        self._entries: dict = {}

    def get(self, objects: tuple, key: tuple, compute: Callable[[], Any]) -> Any:
        full = (*map(id, objects), *key)
        hit = self._entries.get(full)
        # tuples compare their items by identity first, and trajectories
        # (eq=False) only by identity: the very same objects
        if hit is not None and hit[0] == objects:
            return hit[1]
        answer = compute()
        self._put(full, objects, answer)
        return answer

    def known(self, objects: tuple, key: tuple) -> bool:
        hit = self._entries.get((*map(id, objects), *key))
        return hit is not None and hit[0] == objects

    def put(self, objects: tuple, key: tuple, answer: Any) -> None:
        """Remember ``answer`` as ``get`` would have (for answers computed
        several at once)."""
        self._put((*map(id, objects), *key), objects, answer)

    def _put(self, full: tuple, objects: tuple, answer: Any) -> None:
        if len(self._entries) >= self.size:
            del self._entries[next(iter(self._entries))]
        self._entries[full] = (objects, answer)
