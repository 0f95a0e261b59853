"""Read rosbag2 MCAP bags (complete or truncated) with the ``mcap`` library.

:func:`open_bag` accepts a bag directory (``metadata.yaml`` + ``*.mcap``), a
directory whose ``metadata.yaml`` is missing (a SIGKILLed recording: the
metadata is reconstructed from the MCAP records, in rosbag2's v9 layout), or a
single ``.mcap`` file. Messages are read sequentially with
``mcap.stream_reader.StreamReader``, which needs no summary section, so a
truncated file yields every record that was completely written (every chunk up
to the recorder's last flush); :attr:`Bag.truncated` tells whether that
happened. Bad input raises :class:`BagError` with a one-line message and a
``kind`` (``missing``, ``not_a_bag``, ``truncated``, ``unknown_type``,
``missing_topics``).

A bag is *clean* when its MCAP ends with a footer, ``metadata.yaml`` exists and
its ``recording_summary.json`` (ours; absent for bags of other recorders) does not
say the recorder failed to close it; :func:`integrity` lists what is wrong
otherwise and :attr:`Bag.warning` is that, in one line. The bag's own description
(``custom_data``: scenario, case, robots) comes from the MCAP's last ``rosbag2``
metadata record (written at open and at close, as rosbag2 does), so a cut bag
still says what it is; ``metadata.yaml`` only when the MCAP has none.
:func:`count_messages` gives the messages per topic that the bag's MCAP file(s)
really hold (what the supervisor reports as recorded).
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator, Optional

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from . import metadata as md
from . import typestore as ts

SUMMARY_FILE = md.SUMMARY_FILE
MAGIC = b"\x89MCAP0\r\n"


class BagError(Exception):
    """Bad input; ``str(e)`` is one line naming the problem."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass
class TopicInfo:
    """One topic (MCAP channel) of a bag."""

    name: str
    msgtype: str
    count: int = 0
    schema_encoding: str = ""
    schema_text: str = ""
    offered_qos_profiles: list = field(default_factory=list)
    type_description_hash: str = ""
    serialization_format: str = "cdr"
    decode_as: str = ""          # typestore name to decode with (ensure_type; an alias for an older layout)


@dataclass(frozen=True)
class BagMessage:
    """One serialized message as stored."""

    topic: str
    msgtype: str
    log_time: int       # ns, rosbag2 recv_timestamp
    publish_time: int   # ns, rosbag2 send_timestamp
    data: bytes
    sequence: int = 0


@dataclass
class Bag:
    """An opened bag: its files, topics, metadata and whether its MCAP was cut short."""

    path: Path
    files: list[Path]
    metadata: dict[str, Any]
    metadata_reconstructed: bool
    topics: dict[str, TopicInfo]
    truncated: bool
    start_ns: int
    end_ns: int
    problems: list[str] = field(default_factory=list)
    embedded_metadata: Optional[dict[str, Any]] = None   # the MCAP's last 'rosbag2' record
    recording_summary: Optional[dict[str, Any]] = None   # recording_summary.json, if any
    header: tuple[str, str] = ("", "")                   # MCAP header (profile, library)
    records: dict[str, list[dict[str, str]]] = field(default_factory=dict)  # every Metadata record, by name

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    @property
    def clean(self) -> bool:
        """Footer, metadata.yaml, and no recorder summary saying it was not closed."""
        return not integrity(self)

    @property
    def warning(self) -> Optional[str]:
        """One line saying how the bag is incomplete, or None for a clean bag."""
        issues = integrity(self)
        if not issues:
            return None
        span = (self.end_ns - self.start_ns) * 1e-9 if self.message_count else 0.0
        repaired = not self.truncated and not self.metadata_reconstructed
        return (f"{self.path} was not closed cleanly ({'; '.join(issues)}): using the {self.message_count} "
                f"message(s) it holds ({span:.2f} s)" + ("; what came after its recorder's last flush is lost"
                                                        if repaired else f"; repair with scripts/reindex.sh {self.path}"))

    def messages(self, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
        """Messages in file order (= recording order), optionally only of ``topics``."""
        want = set(topics) if topics is not None else None
        for f in self.files:
            for m in _scan(f, None)[1]:
                if want is None or m.topic in want:
                    yield m

    def decode(self, msg: BagMessage) -> Any:
        """The rosbags message of ``msg`` (raises BagError unknown_type), by the bag's own definition of its
        type when that differs from ours (``typestore.decoding_type``: a bag recorded before fields were
        appended reads as recorded)."""
        ensure_type(self, msg.topic)
        return ts.deserialize(self.topics[msg.topic].decode_as or msg.msgtype, msg.data)


def ensure_type(bag: Bag, topic: str) -> None:
    """Make sure the typestore knows ``topic``'s type (from the bag's schema if needed)."""
    info = bag.topics[topic]
    if info.decode_as:
        return
    name = ts.decoding_type(info.msgtype, info.schema_encoding, info.schema_text)
    if name is None:
        raise BagError("unknown_type", f"{bag.path}: unknown message type {info.msgtype} on {topic}")
    info.decode_as = name


@dataclass
class _ScanState:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    start: int = 2**63 - 1
    end: int = 0
    complete: bool = False
    error: str = ""
    metadata: dict[str, list[dict[str, str]]] = field(default_factory=dict)
    header: Optional[tuple[str, str]] = None


def _scan(path: Path, state: Optional[_ScanState]) -> tuple[_ScanState, Iterator[BagMessage]]:
    st = state or _ScanState()

    def gen() -> Iterator[BagMessage]:
        with open(path, "rb") as f:
            try:
                for rec in StreamReader(f, skip_magic=False, emit_chunks=False, record_size_limit=2**31).records:
                    if isinstance(rec, Header):
                        st.header = (rec.profile, rec.library)
                    elif isinstance(rec, Schema):
                        st.schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        st.channels[rec.id] = rec
                    elif isinstance(rec, Message):
                        ch = st.channels.get(rec.channel_id)
                        if ch is None:
                            continue
                        st.counts[rec.channel_id] = st.counts.get(rec.channel_id, 0) + 1
                        st.start, st.end = min(st.start, rec.log_time), max(st.end, rec.log_time)
                        sc = st.schemas.get(ch.schema_id)
                        yield BagMessage(ch.topic, sc.name if sc else "", rec.log_time, rec.publish_time, rec.data,
                                         rec.sequence)
                    elif isinstance(rec, Metadata):
                        st.metadata.setdefault(rec.name, []).append(dict(rec.metadata))
                    elif isinstance(rec, Footer):
                        st.complete = True
            except (McapError, EOFError, ValueError, OSError, KeyError, UnicodeDecodeError, RuntimeError) as e:
                st.error = f"{type(e).__name__}: {e}".strip()
            except Exception as e:  # noqa: BLE001 - struct.error, decompression errors of a cut file
                st.error = f"{type(e).__name__}: {e}".strip()

    return st, gen()


def _full_scan(path: Path) -> _ScanState:
    st, it = _scan(path, None)
    for _ in it:
        pass
    return st


def _check_mcap_file(f: Path) -> None:
    with open(f, "rb") as fh:
        head = fh.read(len(MAGIC))
    if head != MAGIC:
        if len(head) < len(MAGIC) and MAGIC.startswith(head):
            raise BagError("truncated", f"{f}: truncated MCAP ({len(head)} bytes, no complete header)")
        raise BagError("not_a_bag", f"{f}: not an MCAP file (bad magic)")


def open_bag(path: str | Path) -> Bag:
    """Open a bag directory or .mcap file; BagError (one line) on bad input."""
    p = Path(path)
    if not p.exists():
        raise BagError("missing", f"{p}: no such bag (path does not exist)")
    meta_file = p / "metadata.yaml" if p.is_dir() else None
    meta: Optional[dict[str, Any]] = None
    if meta_file is not None and meta_file.is_file():
        try:
            meta = (yaml.safe_load(meta_file.read_text()) or {})["rosbag2_bagfile_information"]
        except (yaml.YAMLError, KeyError, TypeError) as e:
            raise BagError("not_a_bag", f"{meta_file}: not rosbag2 metadata ({type(e).__name__})") from None
        if meta.get("storage_identifier") != "mcap":
            raise BagError("not_a_bag", f"{p}: storage '{meta.get('storage_identifier')}' is not mcap")
        files = [p / r for r in meta.get("relative_file_paths", [])]
        missing = [str(f) for f in files if not f.is_file()]
        if missing or not files:
            raise BagError("not_a_bag", f"{p}: metadata.yaml lists missing file(s) {', '.join(missing) or '(none)'}")
    elif p.is_dir():
        files = sorted(p.glob("*.mcap"))
        if not files:
            raise BagError("not_a_bag", f"{p}: not a bag (no metadata.yaml and no .mcap file)")
    else:
        files = [p]
    for f in files:
        _check_mcap_file(f)
    complete, errors, states = True, [], []
    topics: dict[str, TopicInfo] = {}
    for f in files:
        st = _full_scan(f)
        states.append(st)
        complete &= st.complete
        if st.error and not st.complete:
            errors.append(f"{f.name}: {st.error}")
        for name, info in _topics(st).items():
            if name in topics:
                topics[name].count += info.count
            else:
                topics[name] = info
    if not complete and not topics:
        raise BagError("truncated", f"{p}: truncated MCAP holds no complete channel/message ({'; '.join(errors)})")
    with_msgs = [st for st in states if st.counts]
    start = min((st.start for st in with_msgs), default=0)
    end = max((st.end for st in with_msgs), default=0)
    records: dict[str, list[dict[str, str]]] = {}
    for st in states:
        for name, recs in st.metadata.items():
            records.setdefault(name, []).extend(recs)
    embedded = next((m for m in map(md.parse_serialized, reversed(records.get(md.RECORD_NAME, []))) if m), None)
    reconstructed = meta is None
    if meta is None:
        meta = reconstruct_metadata(files, topics, start if with_msgs else None, end if with_msgs else None, embedded)
    summary = None
    if p.is_dir() and (p / SUMMARY_FILE).is_file():
        try:
            summary = json.loads((p / SUMMARY_FILE).read_text())
        except (OSError, ValueError):
            summary = {"closed": False, "error": f"{SUMMARY_FILE} unreadable"}
    return Bag(p, files, meta, reconstructed, topics, not complete, start, end, errors, embedded,
               summary if isinstance(summary, dict) else None, states[0].header or ("", ""), records)


def _topics(st: _ScanState) -> dict[str, TopicInfo]:
    out: dict[str, TopicInfo] = {}
    by_id = {s.id: s for s in st.schemas.values()}
    for cid, ch in sorted(st.channels.items()):
        sc = by_id.get(ch.schema_id)
        info = out.setdefault(ch.topic, TopicInfo(
            ch.topic, sc.name if sc else "", 0, sc.encoding if sc else "",
            sc.data.decode("utf-8", "replace") if sc else "", md.load_qos(ch.metadata.get("offered_qos_profiles", "")),
            ch.metadata.get("topic_type_hash", ""), ch.message_encoding))
        info.count += st.counts.get(cid, 0)
    return out


def reconstruct_metadata(files: list[Path], topics: dict[str, TopicInfo], start_ns: Optional[int],
                         end_ns: Optional[int], embedded: Optional[dict[str, Any]]) -> dict[str, Any]:
    """rosbag2 v9 ``rosbag2_bagfile_information`` rebuilt from the MCAP records (what ``ros2 bag reindex`` does).

    Counts, times, topics (type, QoS, type hash) from the records the file holds;
    ``custom_data`` and ``ros_distro`` from its last ``rosbag2`` metadata record.
    """
    entries = [md.TopicEntry(t.name, t.msgtype, t.offered_qos_profiles, t.type_description_hash,
                             t.serialization_format, t.count) for t in topics.values()]
    emb = embedded or {}
    return md.bag_metadata([f.name for f in files], entries, start_ns, end_ns, emb.get("custom_data") or {},
                           str(emb.get("ros_distro") or ""))


def integrity(bag: Bag) -> list[str]:
    """What makes ``bag`` not clean (empty list for a clean bag), each a short phrase."""
    out = []
    if bag.truncated:
        out.append("no MCAP footer: cut short")
    if bag.metadata_reconstructed and bag.path.is_dir():
        out.append("no metadata.yaml")
    s = bag.recording_summary
    if s is not None and s.get("closed") is False:
        out.append(f"{SUMMARY_FILE} says the recorder did not close it"
                   + (" (reindexed since)" if s.get("reindexed") else "")
                   + (f": {s['error']}" if s.get("error") else ""))
    return out


def custom_data(bag: Bag) -> dict[str, str]:
    """The bag's ``custom_data``: from the MCAP's own last ``rosbag2`` record, else metadata.yaml."""
    emb = (bag.embedded_metadata or {}).get("custom_data")
    if isinstance(emb, dict) and emb:
        return {str(k): str(v) for k, v in emb.items()}
    return dict(bag.metadata.get("custom_data") or {})


def count_messages(bag_dir: str | Path) -> dict[str, int]:
    """Messages per topic that the bag's MCAP file(s) hold (every channel, 0 included).

    Works on a clean bag and on a truncated one (a SIGKILLed recording: the
    complete chunks before the cut), read with the ``mcap`` library's
    ``StreamReader`` (not with our writer's bookkeeping). ``bag_dir``: a bag
    directory or one ``.mcap`` file. A file cut before its first complete channel
    holds no message: ``{}``. Raises :class:`BagError` (one line) when the path is
    missing or not a bag. Stable API: the supervisor's "recorded" counts.
    """
    try:
        return {t: i.count for t, i in open_bag(bag_dir).topics.items()}
    except BagError as e:
        if e.kind == "truncated":
            return {}
        raise
