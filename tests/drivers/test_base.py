"""drivers.base: the faster ``__init__`` of the frozen dataclasses built per frame keeps them what
they were (frozen, hashable, comparable, dataclasses with the same signature and defaults)."""

from __future__ import annotations

import dataclasses
import inspect
import pickle

import pytest

from drivers.base import (
    DeviceTime,
    Frame,
    Heading,
    Motion,
    Position,
    Velocity,
    WaterSpeed,
    fast_init,
    payload_dict,
    payload_fields,
)
from gateway.samples import Record, Sample


def _reference(cls: type) -> type:
    """The same class as dataclasses makes it, without fast_init."""
    fs = [(f.name, f.type, f) for f in dataclasses.fields(cls)]
    return dataclasses.make_dataclass(
        cls.__name__, [(n, t, dataclasses.field(default=f.default))
                       if f.default is not dataclasses.MISSING else (n, t) for n, t, f in fs],
        frozen=True, slots=True)


@pytest.mark.parametrize("cls", [Frame, Heading, Motion, Velocity, Position, DeviceTime,
                                 WaterSpeed, Record, Sample])
def test_fast_init_keeps_the_dataclass(cls: type) -> None:
    assert cls.__init__.__code__.co_filename == "<string>"  # fast_init replaced it
    ref = _reference(cls)
    assert [(p.name, p.default) for p in inspect.signature(cls).parameters.values()] == [
        (p.name, p.default) for p in inspect.signature(ref).parameters.values()]
    required = [f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING]
    values = {f.name: i + 1 for i, f in enumerate(dataclasses.fields(cls))}
    for kwargs in ({n: values[n] for n in required}, values):
        a = cls(**kwargs)
        b = ref(**kwargs)
        assert dataclasses.astuple(a) == dataclasses.astuple(b)
        assert a == cls(*[kwargs.get(f.name, f.default) for f in dataclasses.fields(cls)])
        assert hash(a) == hash(cls(**kwargs))
        assert repr(a).split("(", 1)[1] == repr(b).split("(", 1)[1]
        assert pickle.loads(pickle.dumps(a)) == a
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(a, dataclasses.fields(cls)[0].name, 0)
    with pytest.raises(TypeError):
        cls(*range(len(dataclasses.fields(cls)) + 1))  # too many
    if required:
        with pytest.raises(TypeError, match=required[-1]):
            cls(**{n: 1 for n in required[:-1]})
    first = dataclasses.fields(cls)[0].name
    assert getattr(dataclasses.replace(cls(**values), **{first: 99}), first) == 99


def test_fast_init_leaves_what_it_cannot_handle_alone() -> None:
    @dataclasses.dataclass(frozen=True, slots=True)
    class WithFactory:
        xs: list[int] = dataclasses.field(default_factory=list)

    @dataclasses.dataclass(frozen=True)
    class NoSlots:
        x: int = 0

    @dataclasses.dataclass(slots=True)
    class NotFrozen:
        x: int = 0

    @dataclasses.dataclass(frozen=True, slots=True)
    class PostInit:
        x: int = 0

        def __post_init__(self) -> None:
            object.__setattr__(self, "x", self.x + 1)

    for cls in (WithFactory, NoSlots, NotFrozen, PostInit):
        before = cls.__init__
        fast_init(cls)
        assert cls.__init__ is before
    assert WithFactory().xs == [] and PostInit(1).x == 2


def test_payload_dict_leaves_out_what_was_not_sent() -> None:
    assert payload_fields(Heading) == ("heading_deg", "rot_deg_s", "magnetic", "source")
    assert payload_dict(Heading(heading_deg=1.5, source="HEHDT")) == {
        "heading_deg": 1.5, "magnetic": False, "source": "HEHDT"}
    assert payload_dict(Motion(heave_m=0.0, valid=False)) == {
        "heave_m": 0.0, "valid": False, "source": ""}


def test_payload_dict_of_every_payload_type_matches_the_fields() -> None:
    import random

    from drivers.base import TOPIC_OF, payload_dict_of

    rnd = random.Random(2)
    for t in TOPIC_OF:
        fs = dataclasses.fields(t)
        for _ in range(50):
            kw = {f.name: (None if rnd.random() < 0.4 and f.default is None
                           else (rnd.random() if f.type != "str" else "s")) for f in fs}
            p = t(**kw)
            want = {f.name: getattr(p, f.name) for f in fs if getattr(p, f.name) is not None}
            assert payload_dict_of(t)(p) == want == payload_dict(p)
            assert list(payload_dict(p)) == list(want)  # field order kept
