"""`IndexedTask`: a task function that keeps its task's index, for pools' `imap_unordered`
(the sweep's executors and the AMS driver's replica pieces) [bottom layer]."""
from __future__ import annotations


class IndexedTask:
    """fn(x) with its task index: called on (i, x), returns (i, fn(x)), so results that
    arrive in any order can be put back in task order (picklable when fn is)."""

    def __init__(self, fn):
        self.fn = fn

    def __call__(self, item):
        i, x = item
        return i, self.fn(x)
