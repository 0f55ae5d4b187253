"""Delivering events to subscribers: one thread per queue calls them, in the order put."""

from __future__ import annotations

import logging
import threading
from collections import deque
from collections.abc import Callable
from typing import Generic, TypeVar

logger = logging.getLogger(__name__)

E = TypeVar("E")


class EventQueue(Generic[E]):
    """Subscribers and the events waiting for them; `put` never blocks on a subscriber.

    `merge(last, new)` may fold an event into the last one still waiting (returning the
    merged event, or None to queue `new`), so a slow subscriber gets fewer, never stale, updates
    and the queue stays short.
    """

    def __init__(self, name: str, merge: Callable[[E, E], E | None]) -> None:
        self._merge = merge
        self._cond = threading.Condition()
        self._events: deque[E] = deque()
        self._subscribers: list[Callable[[E], None]] = []
        self._closed = False
        self._thread = threading.Thread(target=self._deliver, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        """Deliver what is waiting, then end the thread."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        if self._thread.is_alive():
            self._thread.join()

    def subscribe(self, callback: Callable[[E], None]) -> None:
        with self._cond:
            self._subscribers.append(callback)

    def unsubscribe(self, callback: Callable[[E], None]) -> None:
        with self._cond:
            if callback in self._subscribers:
                self._subscribers.remove(callback)

    def put(self, event: E) -> None:
        with self._cond:
            merged = self._merge(self._events[-1], event) if self._events else None
            if merged is None:
                self._events.append(event)
            else:
                self._events[-1] = merged
            self._cond.notify_all()

    def _deliver(self) -> None:
        while True:
            with self._cond:
                while not self._events and not self._closed:
                    self._cond.wait()
                if not self._events:
                    return
                event = self._events.popleft()
                subscribers = list(self._subscribers)
            for callback in subscribers:
                try:
                    callback(event)
                except Exception:
                    logger.exception("event subscriber %r failed on %r", callback, event)
