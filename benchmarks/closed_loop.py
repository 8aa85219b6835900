"""Deprecated: moved to :mod:`footforce.control.simulation`; this alias of it goes in the next release
(every name read here warns, naming the new home: :mod:`footforce._moved`)."""

from footforce._moved import MOVED, alias

__getattr__, __dir__ = alias(__name__, MOVED[__name__])
