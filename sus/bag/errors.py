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


class NotMcapFile(BagError):
    """A file of a bag without the MCAP magic at its start (empty, text, another format):
    no MCAP file at all, nothing in it to recover."""

    def __init__(self, path):
        super().__init__(f'{path}: not an MCAP file')
        self.path = path


class InconsistentCounts(BagError):
    """A metadata.yaml whose message counts (the bag's, a topic's, a file's) differ from
    those of the files it lists, read whole: edited, or written for other files.

    ``differing`` says each count that differs (sus.bag.metadata.count_differences).
    """

    def __init__(self, path, differing):
        super().__init__(f'{path}: message counts other than those the files hold '
                         f'({", ".join(differing)}): the bag is inconsistent; '
                         f'`sus bag repair` rewrites it from the files')
        self.path = path
        self.differing = differing


class OtherRunFile(BagError):
    """A file of a bag folder whose run description (its ``sus`` record) is another run's
    than the bag's: never read with the bag's, whether metadata.yaml lists it or not.

    ``differing`` says what differs (sus.bag.reader.differences); ``listed_in`` is the
    metadata.yaml that lists it, if one does (written so by an older ``sus bag repair``).
    """

    def __init__(self, path, differing, listed_in=None):
        what = f'of another run than the bag (run description differing in ' \
               f'{", ".join(differing)})'
        if listed_in is None:
            text = f'{what}: not read; move it out of {path.parent}'
        else:
            text = (f'{what}, yet {listed_in} lists it: the bag is inconsistent, not read; '
                    f'move it out of {path.parent} and run `sus bag repair`')
        super().__init__(f'{path}: {text}')
        self.path = path
        self.differing = differing


class CopiedFile(BagError):
    """Two files of a bag folder holding the same messages (the first of each: the same
    topic, log time and bytes), one a copy of the other, whole or in part: read both, every
    message would be read twice. ``first`` is (topic, log time [ns], bytes) of that message.
    """

    def __init__(self, earlier, later, first, then=None):
        then = then or f'not read; move one of them out of {later.parent}'
        super().__init__(f'{earlier} and {later} hold the same messages (the first of each: '
                         f'{first[0]} at log time {first[1]} ns): one is a copy of the '
                         f'other, its messages would be read twice; {then}')
        self.paths = earlier, later
        self.first = first
