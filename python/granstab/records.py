"""Records that still unpack like the tuples they replaced.

Several results (eigs_near's NearResult, the reduced problem, a bracket of
an event, ...) used to be plain tuples and are now frozen dataclasses with
named fields. Callers written against the tuples (`lam, vec, sigma =
eigs_near(...)`) keep working because these records also iterate over their
fields in order. The base class lives here, outside any one subpackage,
because spectrum, rootfind and bracketing all build such records.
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
