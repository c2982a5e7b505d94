"""The processor contract: what turns samples into derived records (synchronisation, estimators).

:class:`Processor` is the base every processor derives from. The daemon and replay drive it the
same way and call its methods directly, never looking a capability up by name: :meth:`process`
for each batch of samples, :meth:`take_heavy` after each batch (the daemon; with
:attr:`~Processor.defer_heavy` set), :meth:`finish` at the end of input. It sits below replay,
the daemon and the processing chain, and imports only the sample types.
"""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence

from gateway.samples import Record, Sample

#: A deferred heavy update (an estimator's), run on a worker thread: the records it makes.
HeavyJob = Callable[[], list[Record]]


class Processor(abc.ABC):
    """What consumes samples and produces derived records (synchronisation, estimators).

    Driven only by the samples' own times, never by a wall clock, so that live and replay agree:
    the records made must not depend on how the samples were batched. A subclass implements
    :meth:`process`; :meth:`finish` and :meth:`take_heavy` have defaults for a processor that
    holds nothing back and has no heavy work.

    Attributes
    ----------
    defer_heavy : bool
        False (replay, the default): heavy updates that come due run inside :meth:`process`.
        True (the live daemon, which runs :meth:`process` on its event loop): they are left for
        :meth:`take_heavy`, which hands them over as a job for a worker thread. A processor
        without heavy work ignores it.
    """

    defer_heavy: bool = False

    @abc.abstractmethod
    def process(self, samples: Sequence[Sample]) -> list[Record]:
        """Consume a batch of samples, in time order as they arrived.

        Parameters
        ----------
        samples : sequence of Sample
            The next samples of the stream.

        Returns
        -------
        list of Record
            The derived records that these samples completed (often none).
        """

    def finish(self) -> list[Record]:
        """End of input: the records of what the processor still holds.

        Called once, after the last :meth:`process`, with :attr:`defer_heavy` False (any heavy
        update runs here). The default holds nothing.

        Returns
        -------
        list of Record
            The records still held (none by default).
        """
        return []

    def take_heavy(self) -> HeavyJob | None:
        """The heavy updates that came due in :meth:`process` since the last call, as one job.

        Only used with :attr:`defer_heavy`: the caller runs the job on a worker thread and
        publishes its records, before the next :meth:`process`. The default has none.

        Returns
        -------
        callable or None
            A job returning its records, or None when nothing is due.
        """
        return None
