"""Named registries: the one kind of module-level state the package keeps, on purpose.

A ``Registry`` maps names to records (``descriptors.Descriptor``,
``estimation.EstimatorEntry``) that several stages share: registering a new descriptor or
estimator is one call, and every place that lists them (the pipeline, the features cache,
the studies and their tables) reads the same registry. Names are identifiers, a taken
name is refused unless ``replace=True``, and an unknown name is an error that lists the
registered ones under the caller's argument name.
"""

from __future__ import annotations

__all__ = ["Registry"]


class Registry:
    """An ordered mapping of names to records, with clear errors.

    Parameters
    ----------
    what : str
        What is registered, for messages (e.g. ``"descriptor"``).
    argument : str
        The argument name an unknown name is reported under (e.g. ``"method"``).

    Examples
    --------
    >>> r = Registry("colour", "color")
    >>> r.add("red", (0, 0, 255))
    (0, 0, 255)
    >>> r.get("red"), r.names()
    ((0, 0, 255), ('red',))
    >>> r.get("blue")
    Traceback (most recent call last):
    ...
    ValueError: color must be one of ('red',), got 'blue'
    """

    def __init__(self, what: str, argument: str):
        self.what = what
        self.argument = argument
        self._entries: dict = {}

    def add(self, name: str, entry, *, replace: bool = False):
        """Register ``entry`` under ``name``; returns ``entry``.

        Parameters
        ----------
        name : str
            An identifier.
        entry : object
            The record.
        replace : bool
            Allow replacing an entry of the same name.

        Returns
        -------
        object
            ``entry``.

        Raises
        ------
        ValueError
            ``name`` is not an identifier, or is taken and ``replace`` is False.
        """
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(f"a {self.what}'s name must be an identifier, got {name!r}")
        if name in self._entries and not replace:
            raise ValueError(f"a {self.what} named {name!r} is registered already (replace=True to "
                             "replace it)")
        self._entries[name] = entry
        return entry

    def remove(self, name: str) -> None:
        """Unregister ``name`` (e.g. a test's own entry).

        Parameters
        ----------
        name : str
            A registered name.

        Raises
        ------
        ValueError
            Not registered.
        """
        self.get(name)
        del self._entries[name]

    def get(self, name: str):
        """The entry registered under ``name``.

        Parameters
        ----------
        name : str
            A registered name.

        Returns
        -------
        object
            The entry.

        Raises
        ------
        ValueError
            Not registered (the message lists the registered names).
        """
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise ValueError(f"{self.argument} must be one of {self.names()}, got {name!r}") from None

    def names(self) -> tuple[str, ...]:
        """Registered names, in registration order.

        Returns
        -------
        tuple of str
            The names ``get`` accepts.
        """
        return tuple(self._entries)
