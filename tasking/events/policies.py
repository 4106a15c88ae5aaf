"""Policies and the policy manager (thesis 4.3).

A policy ``S+`` (send) or ``S-`` (do not send) is defined for a tag. Each
event has a policy state ``S+``, ``S-`` or ``D`` (default); the central
default makes the system *communicative* (``D`` sends) or *silent*.

Policies are defined sequentially. The state of an event is obtained by
applying, in definition order, the policies of the tags it carries (its
type's tags from the :class:`~tasking.events.tags.TagRegistry`, the tags on
the event, and ``criticality.<level>``), starting from ``D``:

- from ``D`` the state is simply overwritten, no conflict;
- from ``S+``/``S-`` a different policy overwrites it *and marks a conflict*;
- the same policy changes nothing.

This is Table 4.1: with ``S+ -> T1`` then ``S- -> T2``, an event tagged
T1 and T2 ends ``S-*``. Defining a policy for a tag that already has one
replaces it and moves it to the end of the order. A conflicting state is
resolved by the :class:`ConflictMode`: ``last_wins`` keeps the preliminary
(most recent) policy, ``default`` falls back to ``D``, ``ask`` asks the
supervisor through a :class:`ConflictResolver` (the query manager of
thesis 5.1, a hook until it lands); until an answer arrives the
preliminary policy applies.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping
from collections.abc import Sequence as Seq
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

from tasking.events.errors import EventError, dumps
from tasking.events.event import Criticality, Event, check_event_type, check_tag
from tasking.events.tags import TagRegistry
from tasking.jsonfile import read_json

__all__ = [
    "Conflict",
    "ConflictMode",
    "ConflictResolver",
    "Decision",
    "EventPolicy",
    "Policy",
    "PolicyManager",
    "PolicySet",
    "PolicyStore",
    "RecordedAnswers",
    "TagPolicy",
    "load_policies",
    "save_policies",
]


class Policy(enum.Enum):
    """A policy state: ``S+`` send, ``S-`` do not send, ``D`` the default."""

    SEND = "S+"
    SUPPRESS = "S-"
    DEFAULT = "D"

    @classmethod
    def parse(cls, value: Any, name: str = "policy") -> Policy:
        """From ``"S+"``, ``"S-"`` or ``"D"`` (or a Policy)."""
        if isinstance(value, Policy):
            return value
        for p in cls:
            if value == p.value:
                return p
        raise EventError(name, f"must be S+, S- or D, got {value!r}")


class ConflictMode(enum.Enum):
    """How a conflicting event policy is resolved (thesis 4.3.2)."""

    LAST_WINS = "last_wins"
    DEFAULT = "default"
    ASK = "ask"

    @classmethod
    def parse(cls, value: Any, name: str = "conflict_mode") -> ConflictMode:
        """From its value (or a ConflictMode)."""
        if isinstance(value, ConflictMode):
            return value
        for m in cls:
            if value == m.value:
                return m
        raise EventError(name, f"must be last_wins, default or ask, got {value!r}")


_COMMUNICATIVE = "communicative"
_SILENT = "silent"


def _default(value: Any, name: str) -> Policy:
    if value in (_COMMUNICATIVE, Policy.SEND, "S+"):
        return Policy.SEND
    if value in (_SILENT, Policy.SUPPRESS, "S-"):
        return Policy.SUPPRESS
    raise EventError(name, f"must be 'communicative' or 'silent', got {value!r}")


@dataclass(frozen=True)
class TagPolicy:
    """A policy for a tag.

    Parameters
    ----------
    tag : str
        The tag (``victim``, ``criticality.warning``, ...).
    policy : Policy
        ``S+`` or ``S-``.
    """

    tag: str
    policy: Policy

    def __post_init__(self) -> None:
        check_tag(self.tag, "tag")
        p = Policy.parse(self.policy)
        if p is Policy.DEFAULT:
            raise EventError("policy", "a tag policy is S+ or S-; remove the policy to get D")
        object.__setattr__(self, "policy", p)


@dataclass(frozen=True)
class EventPolicy:
    """The resulting policy of an event (one row of Table 4.1).

    Attributes
    ----------
    state : Policy
        ``S+``, ``S-`` or ``D`` after the sequential definition (the
        preliminary policy if in conflict).
    conflict : bool
        Whether it was set over a different ``S+``/``S-`` (the ``*``).
    sources : tuple of TagPolicy
        The applicable policies, in definition order.
    resolved : Policy
        The state after conflict resolution (``D`` still meaning the default).
    pending : bool
        In ``ask`` mode, the supervisor has not answered yet.
    send : bool
        Whether the event goes to the supervisor.
    """

    state: Policy
    conflict: bool
    sources: tuple[TagPolicy, ...]
    resolved: Policy
    pending: bool
    send: bool

    @property
    def marked(self) -> str:
        """``S+``, ``S-``, ``D`` with ``*`` for a conflict, as printed in Table 4.1."""
        return self.state.value + ("*" if self.conflict else "")


@dataclass(frozen=True)
class Conflict:
    """A conflicting event policy, as put to the supervisor in ``ask`` mode.

    Attributes
    ----------
    event_type : str
    criticality : Criticality
    tags : tuple of str
        The event's tags (including ``criticality.<level>``).
    sources : tuple of TagPolicy
        The contradicting policies, in definition order.
    preliminary : Policy
        The most recent one, applied until the answer arrives.
    """

    event_type: str
    criticality: Criticality
    tags: tuple[str, ...]
    sources: tuple[TagPolicy, ...]
    preliminary: Policy

    def options(self) -> tuple[Policy, ...]:
        """The possible answers: ``S+``, ``S-``, ``D``."""
        return (Policy.SEND, Policy.SUPPRESS, Policy.DEFAULT)


@runtime_checkable
class ConflictResolver(Protocol):
    """Hook for the ``ask`` mode: put a conflict to the supervisor.

    The query manager (thesis 5.1) will implement this. ``ask`` is called
    once per conflicting event type and set of contradicting policies; it
    returns the answer at once, or ``None`` if it will come later through
    :meth:`PolicyManager.resolve`.
    """

    def ask(self, conflict: Conflict) -> Policy | None:
        """The supervisor's answer to ``conflict``, or ``None`` while pending."""
        ...


class RecordedAnswers:
    """A resolver answering from recorded decisions per event type (offline replay).

    Parameters
    ----------
    answers : mapping of str to Policy
        Event type -> answer; types without an answer stay pending.

    Attributes
    ----------
    asked : list of Conflict
        Every conflict that was put to it, in order.
    """

    def __init__(self, answers: Mapping[str, Policy] | None = None) -> None:
        self._answers = dict(answers or {})
        self.asked: list[Conflict] = []

    def ask(self, conflict: Conflict) -> Policy | None:
        """The recorded answer for the conflict's event type, if any."""
        self.asked.append(conflict)
        return self._answers.get(conflict.event_type)


Decision = tuple[bool, tuple[str, ...], tuple[str, Criticality, tuple[str, ...], bool]]
"""What the manager decides for an event: (send, tags to attach, statistics key)."""

_Key = tuple[str, Criticality, tuple[str, ...]]


class PolicyManager:
    """Collects the policies, determines each event's policy and resolves conflicts.

    Parameters
    ----------
    tags : TagRegistry, optional
        The tagging used to map events to tags (a fresh registry with
        automatic prefixes if omitted).
    default : Policy or str
        ``S+``/``"communicative"`` or ``S-``/``"silent"``: what ``D`` means.
    mode : ConflictMode or str
        How conflicts are resolved.
    resolver : ConflictResolver, optional
        Used in ``ask`` mode.
    """

    def __init__(
        self,
        tags: TagRegistry | None = None,
        *,
        default: Policy | str = Policy.SEND,
        mode: ConflictMode | str = ConflictMode.LAST_WINS,
        resolver: ConflictResolver | None = None,
    ) -> None:
        self.tags = tags if tags is not None else TagRegistry()
        self._default = _default(default, "default")
        self._mode = ConflictMode.parse(mode, "mode")
        self.resolver = resolver
        self._policies: dict[str, Policy] = {}
        self._answers: dict[tuple[str, tuple[TagPolicy, ...]], Policy] = {}
        self._asked: set[tuple[str, tuple[TagPolicy, ...]]] = set()
        self._cache: dict[_Key, Decision] = {}
        self.tags.subscribe(self._invalidate)

    @classmethod
    def from_set(
        cls,
        policy_set: PolicySet,
        tags: TagRegistry | None = None,
        *,
        resolver: ConflictResolver | None = None,
    ) -> PolicyManager:
        """A manager loaded with ``policy_set``; its recorded answers serve as resolver by default."""
        if resolver is None and policy_set.answers:
            resolver = RecordedAnswers(dict(policy_set.answers))
        mgr = cls(tags, default=policy_set.default, mode=policy_set.mode, resolver=resolver)
        mgr.load(policy_set)
        return mgr

    # -- definition ------------------------------------------------------------
    @property
    def default(self) -> Policy:
        """What ``D`` means: ``S+`` (communicative) or ``S-`` (silent)."""
        return self._default

    @default.setter
    def default(self, value: Policy | str) -> None:
        self._default = _default(value, "default")
        self._invalidate()

    @property
    def mode(self) -> ConflictMode:
        """The conflict mode."""
        return self._mode

    @mode.setter
    def mode(self, value: ConflictMode | str) -> None:
        self._mode = ConflictMode.parse(value, "mode")
        self._invalidate()

    @property
    def policies(self) -> tuple[TagPolicy, ...]:
        """The tag policies in definition order."""
        return tuple(TagPolicy(t, p) for t, p in self._policies.items())

    def define(self, tag: str, policy: Policy | str) -> None:
        """Define ``policy`` for ``tag`` (replacing and re-ordering an earlier one)."""
        tp = TagPolicy(tag, Policy.parse(policy))
        self._policies.pop(tp.tag, None)
        self._policies[tp.tag] = tp.policy
        self._invalidate()

    def remove(self, tag: str) -> None:
        """Remove the policy of ``tag``.

        Raises
        ------
        EventError
            ``tag`` if it has no policy.
        """
        if tag not in self._policies:
            raise EventError("tag", f"{tag!r} has no policy")
        del self._policies[tag]
        self._invalidate()

    def clear(self) -> None:
        """Remove every policy (and every answer)."""
        self._policies.clear()
        self._answers.clear()
        self._asked.clear()
        self._invalidate()

    def resolve(self, event_type: str, answer: Policy | str) -> None:
        """Record the supervisor's answer for the conflicts of ``event_type``.

        The answer holds as long as the contradicting policies stay the same.
        """
        ans = Policy.parse(answer, "answer")
        hit = False
        for key in list(self._asked):
            if key[0] == event_type:
                self._answers[key] = ans
                hit = True
        if not hit:
            raise EventError("event_type", f"no conflict of {event_type!r} was asked")
        self._invalidate()

    def load(self, policy_set: PolicySet) -> None:
        """Replace the policies, default and mode by those of ``policy_set``."""
        self._policies = {tp.tag: tp.policy for tp in policy_set.policies}
        self._default = policy_set.default
        self._mode = policy_set.mode
        self._answers.clear()
        self._asked.clear()
        self._invalidate()

    def to_set(self, mission: str) -> PolicySet:
        """The current policies as a set to save for ``mission``."""
        return PolicySet(mission=mission, default=self._default, mode=self._mode, policies=self.policies)

    def _invalidate(self) -> None:
        self._cache.clear()

    # -- evaluation ------------------------------------------------------------
    def _tags_of(self, event_type: str, own: tuple[str, ...]) -> tuple[str, ...]:
        reg = self.tags.tags_for(event_type)
        if own:
            reg = tuple(dict.fromkeys((*own, *reg)))
        return reg

    def evaluate(
        self,
        event_type: str,
        criticality: Criticality = Criticality.INFORMATION,
        tags: Iterable[str] = (),
    ) -> EventPolicy:
        """The policy of an event of this type, criticality and own tags.

        In ``ask`` mode this may call the resolver (once per conflict).
        """
        check_event_type(event_type, "event_type")
        # own tags may already hold the criticality tag (a conflict query's acknowledgement
        # carries the tags of the event it asked about): each tag counts once
        all_tags = tuple(dict.fromkeys((*self._tags_of(event_type, tuple(tags)), criticality.tag)))
        state = Policy.DEFAULT
        conflict = False
        sources: list[TagPolicy] = []
        for tag, pol in self._policies.items():
            if tag not in all_tags:
                continue
            sources.append(TagPolicy(tag, pol))
            if state is not Policy.DEFAULT and state is not pol:
                conflict = True
            state = pol
        src = tuple(sources)
        resolved = state
        pending = False
        if conflict:
            if self._mode is ConflictMode.DEFAULT:
                resolved = Policy.DEFAULT
            elif self._mode is ConflictMode.ASK:
                resolved, pending = self._ask(event_type, criticality, all_tags, src, state)
        send = (self._default if resolved is Policy.DEFAULT else resolved) is Policy.SEND
        return EventPolicy(state, conflict, src, resolved, pending, send)

    def _ask(
        self,
        event_type: str,
        criticality: Criticality,
        tags: tuple[str, ...],
        sources: tuple[TagPolicy, ...],
        preliminary: Policy,
    ) -> tuple[Policy, bool]:
        key = (event_type, sources)
        ans = self._answers.get(key)
        if ans is not None:
            return ans, False
        if key not in self._asked:
            self._asked.add(key)
            if self.resolver is not None:
                got = self.resolver.ask(Conflict(event_type, criticality, tags, sources, preliminary))
                if got is not None:
                    ans = Policy.parse(got, "answer")
                    self._answers[key] = ans
                    return ans, False
        return preliminary, True

    def decide(self, event: Event) -> Decision:
        """(send, tags, statistics key) for ``event``; cached per type, criticality and own tags."""
        key = (event.type, event.criticality, event.tags)
        d = self._cache.get(key)
        if d is None:
            ep = self.evaluate(event.type, event.criticality, event.tags)
            tags = self._tags_of(event.type, event.tags)
            d = (ep.send, tags, (event.type, event.criticality, tags, ep.send))
            self._cache[key] = d
        return d

    @property
    def decisions(self) -> Mapping[_Key, Decision]:
        """The decision cache, keyed by (type, criticality, own tags); emptied on every change.

        The dictionary object stays the same, so a hot loop may keep a
        reference and fall back to :meth:`decide` on a miss.
        """
        return self._cache

    def should_send(self, event: Event) -> bool:
        """Whether ``event`` reaches the supervisor."""
        return self.decide(event)[0]

    def table(self, event_types: Iterable[str]) -> dict[str, EventPolicy]:
        """The resulting policy of each type (information criticality, no own tags): Table 4.1."""
        return {t: self.evaluate(t) for t in event_types}

    def conflicts(self, event_types: Iterable[str]) -> tuple[str, ...]:
        """Which of ``event_types`` are in conflict."""
        return tuple(t for t, ep in self.table(event_types).items() if ep.conflict)


# --------------------------------------------------------------------------- policy sets
@dataclass(frozen=True)
class PolicySet:
    """A saved set of policies for a mission (thesis 4.3.1).

    Parameters
    ----------
    mission : str
        Mission name (the file name in a :class:`PolicyStore`).
    default : Policy or str
        ``"communicative"`` (``S+``) or ``"silent"`` (``S-``).
    mode : ConflictMode or str
        Conflict mode.
    policies : tuple of TagPolicy
        In definition order.
    answers : tuple of (event type, Policy)
        Recorded supervisor answers for ``ask`` mode (used by the replay).
    """

    mission: str = "mission"
    default: Policy = Policy.SEND
    mode: ConflictMode = ConflictMode.LAST_WINS
    policies: tuple[TagPolicy, ...] = ()
    answers: tuple[tuple[str, Policy], ...] = field(default=())

    def __post_init__(self) -> None:
        if not isinstance(self.mission, str) or not self.mission.strip():
            raise EventError("mission", f"must be a non-empty string, got {self.mission!r}")
        object.__setattr__(self, "default", _default(self.default, "default"))
        object.__setattr__(self, "mode", ConflictMode.parse(self.mode, "conflict_mode"))
        pols = []
        for i, p in enumerate(self.policies):
            if isinstance(p, TagPolicy):
                pols.append(p)
            else:
                raise EventError(f"policies[{i}]", f"must be a TagPolicy, got {p!r}")
        tags = [p.tag for p in pols]
        dup = next((t for t in tags if tags.count(t) > 1), None)
        if dup is not None:
            raise EventError("policies", f"tag {dup!r} has two policies; keep the one that applies")
        object.__setattr__(self, "policies", tuple(pols))
        answers = []
        for t, a in self.answers:
            check_event_type(t, "answers")
            answers.append((t, Policy.parse(a, f"answers.{t}")))
        object.__setattr__(self, "answers", tuple(answers))

    def to_dict(self) -> dict[str, Any]:
        """The POLICIES-file object."""
        d: dict[str, Any] = {
            "mission": self.mission,
            "default": _COMMUNICATIVE if self.default is Policy.SEND else _SILENT,
            "conflict_mode": self.mode.value,
            "policies": [{"tag": p.tag, "policy": p.policy.value} for p in self.policies],
        }
        if self.answers:
            d["answers"] = {t: a.value for t, a in self.answers}
        return d

    @classmethod
    def from_dict(cls, obj: Any, where: str = "policies") -> PolicySet:
        """Parse a POLICIES-file object; errors name the field (``policies.policies[2].policy``)."""
        if not isinstance(obj, Mapping):
            raise EventError(where, f"must be a JSON object, got {type(obj).__name__}")
        allowed = {"mission", "default", "conflict_mode", "policies", "answers", "description"}
        extra = sorted(set(obj) - allowed)
        if extra:
            raise EventError(f"{where}.{extra[0]}", "unknown field")
        raw = obj.get("policies", [])
        if isinstance(raw, str) or not isinstance(raw, Seq):
            raise EventError(f"{where}.policies", "must be a list of {tag, policy} objects")
        pols = []
        for i, item in enumerate(raw):
            at = f"{where}.policies[{i}]"
            if not isinstance(item, Mapping):
                raise EventError(at, "must be an object {tag, policy}")
            bad = sorted(set(item) - {"tag", "policy"})
            if bad:
                raise EventError(f"{at}.{bad[0]}", "unknown field")
            for req in ("tag", "policy"):
                if req not in item:
                    raise EventError(f"{at}.{req}", "is required")
            try:
                pols.append(TagPolicy(item["tag"], Policy.parse(item["policy"])))
            except EventError as exc:
                raise EventError(f"{at}.{exc.field}", exc.problem) from None
        answers = obj.get("answers", {})
        if not isinstance(answers, Mapping):
            raise EventError(f"{where}.answers", "must be an object {event type: S+|S-|D}")
        try:
            return cls(
                mission=obj.get("mission", "mission"),
                default=obj.get("default", _COMMUNICATIVE),
                mode=obj.get("conflict_mode", ConflictMode.LAST_WINS.value),
                policies=tuple(pols),
                answers=tuple(answers.items()),
            )
        except EventError as exc:
            raise EventError(f"{where}.{exc.field}", exc.problem) from None


def load_policies(path: str | Path) -> PolicySet:
    """Read a POLICIES file; errors name the file and the field."""
    p = Path(path)
    data = read_json(p, EventError)
    try:
        return PolicySet.from_dict(data, "policies")
    except EventError as exc:
        raise EventError(f"{p}: {exc.field.removeprefix('policies.')}", exc.problem) from None


def save_policies(path: str | Path, policy_set: PolicySet) -> None:
    """Write a POLICIES file."""
    Path(path).write_text(dumps(policy_set.to_dict()) + "\n", encoding="utf-8")


class PolicyStore:
    """Policy sets saved per mission in a directory, one ``<mission>.json`` each.

    Parameters
    ----------
    directory : str or Path
        Created on the first save.
    """

    def __init__(self, directory: str | Path) -> None:
        self.directory = Path(directory)

    def _path(self, mission: str) -> Path:
        if not mission or any(c in mission for c in "/\\") or mission.startswith("."):
            raise EventError("mission", f"{mission!r} cannot be a file name")
        return self.directory / f"{mission}.json"

    def save(self, policy_set: PolicySet) -> Path:
        """Save the set under its mission name; returns the file."""
        path = self._path(policy_set.mission)
        self.directory.mkdir(parents=True, exist_ok=True)
        save_policies(path, policy_set)
        return path

    def load(self, mission: str) -> PolicySet:
        """The set saved for ``mission``."""
        path = self._path(mission)
        if not path.exists():
            raise EventError("mission", f"no policy set saved for {mission!r} in {self.directory}")
        return load_policies(path)

    def missions(self) -> tuple[str, ...]:
        """The missions with a saved set, sorted."""
        if not self.directory.is_dir():
            return ()
        return tuple(sorted(p.stem for p in self.directory.glob("*.json")))
