"""Errors of sus.bag: each message names the file (and, for damage, the byte offset)."""


class BagError(Exception):
    """A bag is missing, malformed or cannot be written; the message says which and why."""


class DamagedFile(BagError):
    """An MCAP file ends early or holds a bad record at byte ``offset``."""

    def __init__(self, path, offset, reason):
        super().__init__(f'{path}: {reason} at byte offset {offset}; '
                         f'`sus bag repair` recovers every intact message')
        self.path = path
        self.offset = offset
        self.reason = reason


class UnlistedFile(BagError):
    """A file of a bag folder that its metadata.yaml does not list: the one a killed
    recorder was writing (metadata.yaml is written at each split)."""

    def __init__(self, path):
        super().__init__(f'{path}: not listed in metadata.yaml, unfinished (recorder killed?); '
                         f'`sus bag repair` takes it in')
        self.path = path

