"""A dataclass repr that leaves out fields still at their "absent" value.

Run keys hash the repr of a run's spec (capacity.run.store.run_key), so a field added later is
left out of the repr while it says "none" (0, empty, None): the runs made before it existed keep
their keys and their stored results.

>>> from dataclasses import dataclass
>>> @dataclass
... class P:
...     a: int
...     b: int = 0
...     def __repr__(self) -> str:
...         return repr_without(self, {"b"} if not self.b else set())
>>> P(1), P(1, 2)
(P(a=1), P(a=1, b=2))
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import fields
from typing import Any


def repr_without(obj: Any, hidden: Collection[str]) -> str:
    """The dataclass repr of ``obj`` without the fields named in ``hidden``."""
    shown = [f.name for f in fields(obj) if f.name not in hidden]
    return f"{type(obj).__qualname__}({', '.join(f'{n}={getattr(obj, n)!r}' for n in shown)})"
