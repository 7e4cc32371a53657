"""Exception types with a fixed meaning for the CLI's exit codes."""


class InputError(Exception):
    """Bad input from the user (config, CLI option, data file): exit code 2, one line."""


class ConfigError(InputError):
    """A config value is wrong.  The message starts with the key path it is about."""

    def __init__(self, path: str, message: str):
        self.path = path
        super().__init__(f"{path}: {message}" if path else message)


class Interrupted(Exception):
    """A sweep stopped early on SIGTERM/SIGINT after committing its finished work."""


class RunError(Exception):
    """A runtime failure whose message is complete and says what to do (exit code 1, one
    line): e.g. a full disk during a sweep, whose committed work stays for --resume."""
