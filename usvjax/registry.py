"""Named extension points: a :class:`Registry` per kind, open to other packages.

Controllers, trajectories and vessel presets are each a registry. A package adds one
either by calling the kind's ``register_*`` function, or without any code run by the
user, through a Python entry point in the registry's group (``usvjax.controllers``,
``usvjax.trajectories``, ``usvjax.vessels``, ``usvjax.elements``, ``usvjax.guidance``)::

    [project.entry-points."usvjax.controllers"]
    PD = "my_package:PD_CONTROLLER"

Entry points are loaded on the first lookup or listing, not at ``import usvjax``, so a
broken plugin costs a warning naming it, never the import. Names are case-insensitive.
Why entry points: they are how pytest, matplotlib backends and setuptools commands are
extended, and they need no configuration file of usvjax's own.
"""

from __future__ import annotations

import functools
import importlib.metadata
import sys
import warnings
from collections.abc import Iterator, Mapping
from typing import Generic, TypeVar

__all__ = ["Registry"]

T = TypeVar("T")


@functools.lru_cache(maxsize=4)
def _entry_points(path: tuple[str, ...]) -> importlib.metadata.EntryPoints:
    """Every installed distribution's entry points, all groups, read once per
    ``sys.path`` (``path``): each ``entry_points(group=...)`` call reads every
    distribution's metadata again, and the five registries load together on a
    command's first lookups. Another ``sys.path`` (a plugin folder added) reads again."""
    del path  # the cache key: what importlib.metadata searches
    return importlib.metadata.entry_points()


class Registry(Mapping, Generic[T]):
    """A case-insensitive mapping from names to extension objects of one type.

    Args:
        kind: what is registered, for messages ("controller").
        group: the entry-point group whose entries are loaded on first use.
        type_: the class every registered object must be an instance of.
    """

    def __init__(self, kind: str, group: str, type_: type):
        self.kind, self.group, self.type = kind, group, type_
        self._items: dict[str, T] = {}  # by case-folded name
        self._names: dict[str, str] = {}  # case-folded -> as registered
        self._loaded = False

    def register(self, name: str, obj: T, *, replace: bool = False) -> T:
        """Add ``obj`` under ``name``; refuse a taken name unless ``replace``.

        Args:
            name: a non-empty name without commas or whitespace (it appears in
                comma-separated CLI lists and in file names).
            obj: an instance of the registry's type.
            replace: allow overwriting a registered name.

        Returns:
            ``obj``, so the call can decorate or assign.
        """
        if not isinstance(obj, self.type):
            raise TypeError(
                f"a {self.kind} must be a {self.type.__name__}, got {type(obj).__name__}"
            )
        if not isinstance(name, str) or not name or any(c in name for c in ", \t\n/"):
            raise ValueError(f"{self.kind} name must be a non-empty word, got {name!r}")
        key = self._key(name)
        if key in self._items and not replace and self._items[key] is not obj:
            raise ValueError(f"a {self.kind} named {name!r} is already registered")
        self._items[key] = obj
        self._names[key] = name
        return obj

    def unregister(self, name: str) -> None:
        """Remove ``name`` (tests, and a plugin's own clean-up)."""
        self._items.pop(self._key(name), None)
        self._names.pop(self._key(name), None)

    @staticmethod
    def _key(name: str) -> str:
        return name.casefold()

    def _load_entry_points(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        for ep in _entry_points(tuple(sys.path)).select(group=self.group):
            try:
                obj = ep.load()
                if self._key(ep.name) not in self._items:
                    self.register(ep.name, obj)
            except Exception as exc:  # a broken plugin must not break usvjax
                warnings.warn(
                    f"{self.group} entry point {ep.name!r} ({ep.value}) not loaded: {exc}",
                    stacklevel=2,
                )

    def lookup(self, name) -> T:
        """The object named ``name``; an instance of the type passes through.

        Raises:
            ValueError: an unknown name, with the registered names.
        """
        if isinstance(name, self.type):
            return name
        self._load_entry_points()
        key = self._key(str(name))
        if key in self._items:
            return self._items[key]
        raise ValueError(
            f"unknown {self.kind} {name!r}; choose one of {sorted(self._names.values())}"
        )

    def __getitem__(self, name: str) -> T:
        self._load_entry_points()
        return self._items[self._key(name)]

    def __iter__(self) -> Iterator[str]:
        self._load_entry_points()
        return iter(list(self._names.values()))

    def __len__(self) -> int:
        self._load_entry_points()
        return len(self._items)

    def __contains__(self, name) -> bool:
        self._load_entry_points()
        return isinstance(name, str) and self._key(name) in self._items

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {sorted(self._names.values())})"
