"""The study's errors, in a module that imports nothing of the package: every module may raise them."""


class ConfigError(ValueError):
    """A study config that cannot run; the message names the offending key."""
