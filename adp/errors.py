"""Typed errors raised at the library's boundaries; each message names the bad value and its source."""


class AdpError(Exception):
    """Base class of every error adp raises on purpose."""


class ConfigError(AdpError, ValueError):
    """A configuration file or override is invalid (unknown key, wrong type, out of range)."""


class WorldError(AdpError, ValueError):
    """A world directory or world file is missing or malformed."""


class TransportError(AdpError):
    """A transition file is truncated, corrupt, or of an unsupported version."""


class CheckpointError(AdpError):
    """A policy checkpoint is missing, corrupt, or incompatible."""


class EvaluationError(AdpError, ValueError):
    """Bad arguments to an evaluation (method, policy, worlds)."""
