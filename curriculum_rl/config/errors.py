"""The error a bad config value raises."""


class ConfigError(ValueError):
    """A config value is invalid; the message names the key and what is allowed."""
