"""Virtual serial ports: pty pairs in raw mode behind a stable symlink, as a USB adapter would be.

The simulated device holds the master side; the gateway opens the slave through the symlink (the
way it would open ``/dev/serial/by-id/...``). :meth:`VirtualSerialPort.unplug` closes the pair and
removes the link, so that a reader sees EIO exactly as on a real unplug; :meth:`plug` makes a new
pair (a new ``/dev/pts/N``) and points the same link at it.

Writes are non-blocking: when nobody reads and the tty buffer is full, the bytes are dropped and
counted, as on a real serial line with no listener.
"""

from __future__ import annotations

import contextlib
import os
import termios
import tty
from pathlib import Path

from drivers.nmea0183.framer import format_sentence


class VirtualSerialPort:
    """A pty pair whose slave is reachable at ``link``.

    Parameters
    ----------
    link : Path
        The stable path to create (a symlink to the current ``/dev/pts/N``).
    baudrate : int
        Recorded on the slave's termios (a pty does not pace by it; the writer does).
    """

    def __init__(self, link: str | os.PathLike[str], baudrate: int = 9600) -> None:
        self.link = Path(link)
        self.baudrate = baudrate
        self.master: int | None = None
        self._slave: int | None = None
        self.slave_name = ""
        self.dropped_bytes = 0
        self.written_bytes = 0

    @property
    def plugged(self) -> bool:
        return self.master is not None

    def plug(self) -> None:
        """Create a new pty pair and point the link at it."""
        if self.master is not None:
            return
        master, slave = os.openpty()
        tty.setraw(master)
        tty.setraw(slave)
        attrs = termios.tcgetattr(slave)
        speed = getattr(termios, f"B{self.baudrate}", termios.B9600)
        attrs[4] = attrs[5] = speed
        termios.tcsetattr(slave, termios.TCSANOW, attrs)
        os.set_blocking(master, False)
        self.master, self._slave = master, slave
        self.slave_name = os.ttyname(slave)
        tmp = self.link.with_name(self.link.name + ".tmp")
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        os.symlink(self.slave_name, tmp)
        os.replace(tmp, self.link)  # atomic: a reader never sees a missing or half-made link

    def unplug(self) -> None:
        """Close the pair and remove the link, as pulling the USB plug does."""
        with contextlib.suppress(FileNotFoundError):
            self.link.unlink()
        for fd in (self.master, self._slave):
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.master = self._slave = None

    close = unplug

    def write(self, data: bytes) -> int:
        """Write what the tty takes now; count the rest as dropped. Returns bytes written."""
        if self.master is None:
            self.dropped_bytes += len(data)
            return 0
        try:
            n = os.write(self.master, data)
        except BlockingIOError:
            n = 0
        except OSError:
            n = 0
        self.written_bytes += n
        self.dropped_bytes += len(data) - n
        return n

    def __enter__(self) -> VirtualSerialPort:
        self.plug()
        return self

    def __exit__(self, *exc: object) -> None:
        self.unplug()


def nmea_sentence(body: str) -> bytes:
    """``$`` + body + ``*hh\\r\\n`` (:func:`drivers.nmea0183.framer.format_sentence`)."""
    return format_sentence(body)
