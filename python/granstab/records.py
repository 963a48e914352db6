"""Records that also unpack in the order of their fields.

eigs_near's NearResult, the root-find's Bracket and bracket_event's
EventBracket are frozen dataclasses with named fields; the package reads
them by name, and they still unpack as the tuples they replaced
(`lam, vec, sigma = eigs_near(...)`) for code written against those. The base class lives outside any one subpackage because spectrum,
rootfind and bracketing all build such records.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, ClassVar


class Unpackable:
    """A frozen dataclass that also unpacks like the tuple it replaced, in
    the order of its fields."""

    __dataclass_fields__: ClassVar[dict[str, Any]]

    def __iter__(self) -> Iterator[Any]:
        return iter([getattr(self, name) for name in self.__dataclass_fields__])
