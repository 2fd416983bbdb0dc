"""One registry helper for everything labkit knows by name: methods, tasks, scenarios, bench
items, robots. Names are matched without regard to case (``--method ACC`` is ``acc``
everywhere), an unknown name is an :class:`~labkit.errors.UnknownNameError` that lists the
known ones, and modules that fill a registry are imported on first use (``providers``), so the
CLI starts fast.

Example:
    >>> colours = Registry("colour")
    >>> colours.add("red", "#d62728")
    '#d62728'
    >>> colours.get("RED"), colours.names()
    ('#d62728', ['red'])
    >>> try:
    ...     colours.get("blue")
    ... except UnknownNameError as e:
    ...     print(e)
    unknown colour 'blue'; known colours: red
"""
from __future__ import annotations

import importlib
from typing import Callable, Generic, Iterator, TypeVar

from labkit.errors import UnknownNameError

T = TypeVar("T")


class Registry(Generic[T]):
    """Named entries, in the order they were added."""

    def __init__(self, kind: str, plural: str | None = None, providers: tuple = ()):
        self.kind, self.plural = kind, plural or kind + "s"
        self._providers = list(providers)
        self._entries: dict[str, T] = {}

    @staticmethod
    def key(name: str) -> str:
        return str(name).strip().lower()

    def add(self, name: str, entry: T) -> T:
        """Register ``entry`` under ``name``; a second entry of the same name replaces the first
        (so a test can register a toy method under a fresh name and remove it again)."""
        self._entries[self.key(name)] = entry
        return entry

    def remove(self, name: str) -> None:
        self._entries.pop(self.key(name), None)

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator form of :meth:`add`."""
        def deco(entry: T) -> T:
            return self.add(name, entry)
        return deco

    def _load(self) -> None:
        while self._providers:
            mod = self._providers.pop(0)
            try:
                importlib.import_module(mod)
            except ModuleNotFoundError as e:
                if e.name != mod:  # a provider that is absent (a chapter not written yet) adds nothing;
                    raise          # an import failing inside one is a real error

    def get(self, name: str) -> T:
        self._load()
        k = self.key(name)
        if k not in self._entries:
            raise UnknownNameError(self.kind, name, self._entries, plural=self.plural)
        return self._entries[k]

    def __contains__(self, name) -> bool:
        self._load()
        return self.key(name) in self._entries

    def names(self) -> list[str]:
        self._load()
        return list(self._entries)

    def items(self) -> list[tuple[str, T]]:
        self._load()
        return list(self._entries.items())

    def values(self) -> list[T]:
        self._load()
        return list(self._entries.values())

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())
