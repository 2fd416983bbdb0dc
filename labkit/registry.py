"""The one registry type for everything labkit knows by name (methods, tasks, scenarios, robots, ...):
names matched without regard to case, aliases, an unknown name an
:class:`~labkit.errors.UnknownNameError` listing the known ones, and the modules that fill a
registry (``providers``) imported on first use, so the CLI starts fast.

Example:
    >>> colours = Registry("colour")
    >>> colours.add("red", "#d62728", aliases=("rouge",))
    '#d62728'
    >>> colours.get("RED"), colours.get("Rouge"), colours.names()
    ('#d62728', '#d62728', ['red'])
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
        self._aliases: dict[str, str] = {}

    @staticmethod
    def key(name: str) -> str:
        return str(name).strip().lower()

    def add(self, name: str, entry: T, aliases: tuple = ()) -> T:
        """Register ``entry`` under ``name`` (and ``aliases``, left out of listings); a second one replaces it."""
        self._entries[self.key(name)] = entry
        self._aliases.update({self.key(a): self.key(name) for a in aliases})
        return entry

    def remove(self, name: str) -> None:
        self._entries.pop(self.key(name), None)

    def register(self, name: str, aliases: tuple = ()) -> Callable[[T], T]:
        """Decorator form of :meth:`add`."""
        return lambda entry: self.add(name, entry, aliases)

    def _load(self) -> None:
        while self._providers:
            mod = self._providers.pop(0)
            try:
                importlib.import_module(mod)
            except ModuleNotFoundError as e:
                if e.name != mod:  # a provider that is absent (a chapter not written yet) adds nothing;
                    raise          # an import failing inside one is a real error

    def get(self, name: str) -> T:
        k = self._aliases.get(self.key(name), self.key(name))
        if k not in self._entries:  # the providers only when needed: one may get an entry while it loads
            self._load()
            k = self._aliases.get(self.key(name), self.key(name))
        if k not in self._entries:
            raise UnknownNameError(self.kind, name, self._entries, plural=self.plural)
        return self._entries[k]

    def _loaded(self) -> dict[str, T]:
        self._load()
        return self._entries

    def __contains__(self, name) -> bool:
        return self._aliases.get(self.key(name), self.key(name)) in self._loaded()

    def names(self) -> list[str]:
        return list(self._loaded())

    def items(self) -> list[tuple[str, T]]:
        return list(self._loaded().items())

    def values(self) -> list[T]:
        return list(self._loaded().values())

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    # dict-style access, so a test can monkeypatch.setitem an entry
    __getitem__ = get
    __setitem__ = add
    __delitem__ = remove
