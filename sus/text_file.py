"""A small text file a user names (a params file, a study, a bag's metadata.yaml), read
only if it is one: a FIFO would block the reader until someone writes to it, /dev/zero
never ends (read whole, it took 22 GB before the kernel killed `sus up`)."""

import os
import stat

#: The most a file read here may hold. The files of config/ are a few kB each, and PyYAML
#: reads about 0.1 MB/s here (a 3.4 MB mapping took 36 s), so a file at this bound is read
#: in some 10 s.
MAX_TEXT_BYTES = 1 << 20

_NOT_REGULAR = ((stat.S_ISDIR, 'directory'), (stat.S_ISFIFO, 'FIFO'),
                (stat.S_ISCHR, 'character device'), (stat.S_ISBLK, 'block device'),
                (stat.S_ISSOCK, 'socket'))


def kind_of(mode):
    """What a file of ``mode`` (st_mode) that is no regular file is: 'FIFO', 'directory'..."""
    return next((kind for test, kind in _NOT_REGULAR if test(mode)), 'special file')


class NotAText(ValueError):
    """The path names something other than a regular file of at most MAX_TEXT_BYTES."""


def read_text(path):
    """The UTF-8 text of the regular file ``path`` (links followed).

    Raises OSError where it cannot be opened or read, NotAText (saying why) where it is not
    a regular file or holds more than MAX_TEXT_BYTES, UnicodeDecodeError where it is not
    UTF-8.
    """
    # Not blocking: opening a FIFO would wait for a writer (on a file it does nothing).
    descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    mode = os.fstat(descriptor).st_mode
    if not stat.S_ISREG(mode):
        os.close(descriptor)
        raise NotAText(f'not a regular file (a {kind_of(mode)})')
    with open(descriptor, 'rb') as file:
        data = file.read(MAX_TEXT_BYTES + 1)   # the file may grow as it is read
    if len(data) > MAX_TEXT_BYTES:
        raise NotAText(f'more than {MAX_TEXT_BYTES} bytes (1 MiB), more than such a file needs')
    return data.decode()
