"""Records that still unpack in the order of their fields, with a warning.

eigs_near's NearResult, the root-find's Bracket and bracket_event's
EventBracket are frozen dataclasses with named fields. Code written when
they were tuples (`lam, vec, sigma = eigs_near(...)`) still runs for one
version, with a DeprecationWarning: read the fields by name. The base class
lives outside any one subpackage because spectrum, rootfind and bracketing
all build such records.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from typing import Any, ClassVar


class Unpackable:
    """A frozen dataclass that also unpacks like the tuple it replaced, in
    the order of its fields (deprecated: a DeprecationWarning names the fields)."""

    __dataclass_fields__: ClassVar[dict[str, Any]]

    def __iter__(self) -> Iterator[Any]:
        names = list(self.__dataclass_fields__)
        warnings.warn(
            f"unpacking a {type(self).__name__} is deprecated: read its fields by name ({', '.join(names)})",
            DeprecationWarning,
            stacklevel=2,
        )
        return iter([getattr(self, name) for name in names])
