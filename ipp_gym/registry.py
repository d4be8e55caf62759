"""Open registries: components by name, so that adding one is one class and one registration.

Each extension point of the library keeps one :class:`Registry`:

==========================================  ===================  =========================================
registry                                    what it holds        registered by
==========================================  ===================  =========================================
:data:`ipp_gym.maps.MAP_TYPES`              belief map classes   ``map.type`` (``gp``, ``local_gp``, ``og``)
:data:`ipp_gym.sensors.SENSOR_TYPES`        sensor builders      ``sensor.type`` (``simulated``, ``camera``)
:data:`ipp_gym.objectives.OBJECTIVES`       information terms    ``objective.type``
:data:`ipp_gym.metrics.METRICS`             map metrics          every curve, table and info dict
:data:`ipp_gym.geometry.PRIMITIVES`         obstacle primitives  ``obstacles: [{box: ...}, ...]``
==========================================  ===================  =========================================

A registry maps a name to an object (a class or a function); ``register`` is usable as a
decorator. Looking up an unknown name raises :class:`UnknownComponent` (a ``ValueError`` and
a ``KeyError``) listing the names that exist. Third-party code registers from its own module
(see docs/architecture.md, "Adding a component"); nothing is registered by importing a
module other than the one that defines the component.
"""

from __future__ import annotations

from typing import Generic, Iterator, TypeVar

__all__ = ["Registry", "UnknownComponent"]

T = TypeVar("T")


class UnknownComponent(ValueError, KeyError):
    """A name no registry entry has (the message lists those that exist)."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class Registry(Generic[T]):
    """Named components of one kind, in registration order."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._items: dict[str, T] = {}

    def register(self, name: str, obj: T | None = None, *, replace: bool = False):
        """Register ``obj`` under ``name`` (or, without ``obj``, return a decorator that does).
        A name already taken is an error unless ``replace=True``."""
        if not isinstance(name, str) or not name:
            raise ValueError(f"a {self.kind} name must be a non-empty string, got {name!r}")

        def add(item: T) -> T:
            if name in self._items and not replace and self._items[name] is not item:
                raise ValueError(f"{self.kind} {name!r} is already registered ({self._items[name]!r}); "
                                 "pass replace=True to override it")
            self._items[name] = item
            return item

        return add if obj is None else add(obj)

    def unregister(self, name: str) -> None:
        self._items.pop(name, None)

    def get(self, name: str) -> T:
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise UnknownComponent(self._unknown(name)) from None

    __getitem__ = get

    def check(self, name: str) -> str:
        """``name`` if it is registered, else a ValueError listing the registered names (a
        pydantic ``AfterValidator`` for config fields that name a component)."""
        if name not in self._items:
            raise ValueError(self._unknown(name))
        return name

    def _unknown(self, name: object) -> str:
        return f"unknown {self.kind} {name!r}; registered: {', '.join(self._items) or '(none)'}"

    def names(self) -> tuple[str, ...]:
        return tuple(self._items)

    def items(self):
        return self._items.items()

    def __contains__(self, name: object) -> bool:
        try:
            return name in self._items
        except TypeError:  # an unhashable name (a config's ``type: {x: box}``) names nothing
            return False

    def __iter__(self) -> Iterator[str]:
        return iter(self._items)

    def __len__(self) -> int:
        return len(self._items)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._items)})"


