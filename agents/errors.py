"""Errors a user can make, reported by the command line as one clear line."""

from __future__ import annotations


class UserError(Exception):
    """A mistake in the user's input (file, option, number); printed without a traceback."""
