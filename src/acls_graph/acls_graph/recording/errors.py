"""The one error of the recording package: a path that is not a readable run recording."""


class RunFileError(ValueError):
    """A file or directory that is not a readable run recording; the message says what is wrong with it."""
