"""`CField`: a read-only view of one field of a C struct; `fill`: a struct from a config.

The cffi views (`FirmwareNode`, `FirmwareTfc`, the C robot's `FirmwareEkf` and
`FirmwareTfcView`) expose counters and flags of their structs as Python values. Each of those
reads is the same two steps, look the field up on the struct and convert it (`int`, `bool`),
so they are one descriptor instead of a hand-written property each (decision 0860). Its
`__get__` is typed, so mypy sees `node.tick_index` as an `int` (a `__getattr__` delegation
would not). The other way, a Python config becomes a C config struct through `fill`, one
name list per struct, for the same reason.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, Generic, TypeVar, overload

T = TypeVar("T")


class CField(Generic[T]):
    """`name = CField(holder, convert, doc)`: `convert(self.<holder>.name)`, read-only.

    Args:
        holder: the attribute that holds the cffi struct (e.g. "_node").
        convert: the Python type the field is read as (`int`, `bool`).
        doc: what the value means (the attribute's docstring).
    """

    def __init__(self, holder: str, convert: Callable[[Any], T], doc: str) -> None:
        self._holder = holder
        self._convert = convert
        self._name = ""
        self.__doc__ = doc

    def __set_name__(self, owner: type, name: str) -> None:
        self._name = name  # the struct field has the attribute's name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> CField[T]: ...

    @overload
    def __get__(self, obj: object, owner: type | None = None) -> T: ...

    def __get__(self, obj: object | None, owner: type | None = None) -> CField[T] | T:
        if obj is None:
            return self
        return self._convert(getattr(getattr(obj, self._holder), self._name))

    def __set__(self, obj: object, value: Any) -> None:
        raise AttributeError(f"{self._name} is read-only (a field of the C struct)")


def fill(struct: Any, source: object, names: Iterable[str],
         convert: Callable[[Any], Any] | None = None, suffix: str = "") -> None:
    """Set `struct.<name + suffix> = convert(source.<name>)` for each name, in order.

    Without `convert` the value goes in as it is, so cffi refuses one of the wrong type (a
    float into an integer field) instead of a conversion truncating it.

    Raises:
        AttributeError: a name the source or the struct lacks (a config and its C twin that
            drifted apart).
    """
    for name in names:
        value = getattr(source, name)
        setattr(struct, name + suffix, value if convert is None else convert(value))
