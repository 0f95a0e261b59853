"""Message types for bags: a rosbags typestore with our uav_ugv_msgs, and rosbag2's schema text.

* :func:`typestore` returns rosbags' ROS 2 Jazzy typestore with every
  ``uav_ugv_msgs`` message registered from the installed ``.msg`` files
  (``get_package_share_directory('uav_ugv_msgs')/msg/*.msg``, with a fallback
  to the in-tree ``src/uav_ugv_msgs/msg`` when the package is not installed).
* :func:`message_definition` returns the MCAP schema text of a type exactly as
  rosbag2's ``LocalMessageDefinitionSource`` (Jazzy) builds it: the verbatim
  ``.msg`` file of the root type, then for every dependency (sorted, depth
  first, each once) ``"\\n" + "=" * 80 + "\\nMSG: <dep as written>\\n" + text``.
  When a ``.msg`` file is not installed, rosbags' generated definition (same
  layout, comments stripped) is used instead.
* :func:`type_hash` is the RIHS01 type description hash (``type_description_hash``).
* :func:`register_schema` teaches the typestore a type found only in a bag;
  :func:`decoding_type` gives the name to decode a bag's type with: the
  installed type, or, when the bag's schema has another field layout (a bag
  recorded before a field was appended to one of our messages), the bag's own
  definition registered under an alias, so old bags stay readable.
"""
from __future__ import annotations

import functools
import os
import re
from pathlib import Path
from typing import Optional

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

OUR_PACKAGE = "uav_ugv_msgs"
SEPARATOR = "=" * 80 + "\n"
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
               "int32", "uint32", "int64", "uint64", "string"}
_REPO_MSG_DIR = Path(__file__).resolve().parents[3] / OUR_PACKAGE / "msg"


class UnknownTypeError(KeyError):
    """A message type that neither the typestore nor the bag's schema can describe."""


def share_msg_dir(package: str) -> Optional[Path]:
    """``<share>/<package>/msg`` from the ament index, or None if not found."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:  # pragma: no cover - ament_index is part of the environment
        return None
    try:
        d = Path(get_package_share_directory(package)) / "msg"
    except (PackageNotFoundError, ValueError, LookupError):
        return None
    return d if d.is_dir() else None


def _msg_file(msgtype: str) -> Optional[Path]:
    """The installed .msg file of ``pkg/msg/Name`` (or ``pkg/Name``), if any."""
    parts = msgtype.split("/")
    if len(parts) == 2:
        pkg, ns, name = parts[0], "msg", parts[1]
    elif len(parts) == 3:
        pkg, ns, name = parts
    else:
        return None
    if ns != "msg":
        return None
    d = share_msg_dir(pkg)
    if d is None and pkg == OUR_PACKAGE and _REPO_MSG_DIR.is_dir():
        d = _REPO_MSG_DIR
    f = d / f"{name}.msg" if d is not None else None
    return f if f is not None and f.is_file() else None


def _our_msg_files() -> dict[str, Path]:
    d = share_msg_dir(OUR_PACKAGE) or (_REPO_MSG_DIR if _REPO_MSG_DIR.is_dir() else None)
    if d is None:
        return {}
    return {f"{OUR_PACKAGE}/msg/{p.stem}": p for p in sorted(d.glob("*.msg"))}


@functools.lru_cache(maxsize=1)
def typestore() -> Typestore:
    """rosbags' Jazzy typestore plus every uav_ugv_msgs message (cached, shared)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name, path in _our_msg_files().items():
        types.update(get_types_from_msg(path.read_text(encoding="utf-8"), name))
    store.register(types)
    return store


def _dependencies(text: str, package: str) -> list[str]:
    deps: set[str] = set()
    for m in _MSG_FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in _PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


def _local_full_text(msgtype: str) -> Optional[str]:
    """rosbag2's LocalMessageDefinitionSource::get_full_text, or None if a file is missing."""
    seen: set[str] = set()

    def append(t: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f"definition of {msgtype} too deep")
        f = _msg_file(t)
        if f is None:
            raise FileNotFoundError(t)
        text = f.read_text(encoding="utf-8")
        out = text
        for dep in _dependencies(text, t.split("/")[0]):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + SEPARATOR + "MSG: " + dep + "\n" + append(dep, depth - 1)
        return out

    try:
        return append(msgtype, 50)
    except (FileNotFoundError, RecursionError):
        return None


@functools.lru_cache(maxsize=None)
def message_definition(msgtype: str) -> str:
    """Full ``ros2msg`` schema text of ``msgtype`` with its dependencies (rosbag2 layout)."""
    text = _local_full_text(msgtype)
    if text is not None:
        return text
    store = typestore()
    if msgtype not in store.types:
        raise UnknownTypeError(msgtype)
    return store.generate_msgdef(msgtype, ros_version=2)[0]


@functools.lru_cache(maxsize=None)
def type_hash(msgtype: str) -> str:
    """RIHS01 hash of ``msgtype`` (rosbag2's ``type_description_hash``)."""
    store = typestore()
    if msgtype not in store.types:
        raise UnknownTypeError(msgtype)
    return store.hash_rihs01(msgtype)


def register_schema(msgtype: str, encoding: str, text: str) -> bool:
    """Register ``msgtype`` from a bag's ``ros2msg`` schema if the typestore lacks it.

    Returns True if the type is (now) known.
    """
    store = typestore()
    if msgtype in store.types:
        return True
    if encoding != "ros2msg" or not text.strip():
        return False
    try:
        store.register(_types_from_full_text(msgtype, text))
    except Exception:  # noqa: BLE001 - any parse error means "unknown type"
        return False
    return msgtype in store.types


def decoding_type(msgtype: str, encoding: str, text: str) -> Optional[str]:
    """Typestore name to decode ``msgtype`` with, given the bag's schema (None: unknown type).

    The installed type when the bag's root definition has the same fields (comments
    aside) or the bag gives no ``ros2msg`` schema; else the bag's definition registered
    as ``<msgtype>V<sha1 of the schema, 10 hex>``.
    """
    store = typestore()
    if msgtype not in store.types:
        return msgtype if register_schema(msgtype, encoding, text) else None
    if encoding != "ros2msg" or not text.strip():
        return msgtype
    root = re.split(r"\n?=+\nMSG: ", text, maxsplit=1)[0]
    try:
        fields = get_types_from_msg(root, msgtype)[msgtype][1]
    except Exception:  # noqa: BLE001 - unparsable: decode with the installed type
        return msgtype
    if list(fields) == list(store.fielddefs[msgtype][1]):
        return msgtype
    import hashlib
    alias = f"{msgtype}V{hashlib.sha1(text.encode('utf-8')).hexdigest()[:10]}"
    if alias not in store.types:
        try:
            store.register(_types_from_full_text(alias, text))
        except Exception:  # noqa: BLE001
            return msgtype
    return alias


def _types_from_full_text(msgtype: str, text: str) -> dict:
    """Parse a concatenated rosbag2 definition (root, then ``MSG: dep`` sections)."""
    parts = re.split(r"\n?=+\nMSG: ([^\n]+)\n", text)
    types = dict(get_types_from_msg(parts[0], msgtype))
    for i in range(1, len(parts) - 1, 2):
        name = parts[i].strip()
        if name.count("/") == 1:
            name = name.replace("/", "/msg/")
        if name not in typestore().types:
            types.update(get_types_from_msg(parts[i + 1], name))
    return types


def env_summary() -> dict[str, str]:
    """Where our message files came from (for bag custom_data / debugging)."""
    d = share_msg_dir(OUR_PACKAGE)
    return {"uav_ugv_msgs_share": str(d) if d else str(_REPO_MSG_DIR), "ros_distro": os.environ.get("ROS_DISTRO", "jazzy")}


_NP_DTYPES = {"bool": "bool", "byte": "uint8", "char": "uint8", "int8": "int8", "uint8": "uint8",
              "int16": "int16", "uint16": "uint16", "int32": "int32", "uint32": "uint32",
              "int64": "int64", "uint64": "uint64", "float32": "float32", "float64": "float64"}


def _default(spec: tuple, value: object = None) -> object:
    import numpy as np
    from rosbags.typesys.base import Nodetype

    kind, sub = spec
    if kind == Nodetype.BASE:
        name = sub[0]
        if value is not None:
            return value
        return "" if name == "string" else (False if name == "bool" else (0.0 if name.startswith("float") else 0))
    if kind == Nodetype.NAME:
        return build(sub, value or {}) if not hasattr(value, "__msgtype__") else value
    inner, length = sub
    items = list(value) if value is not None else []
    if kind == Nodetype.ARRAY and not items:
        items = [None] * length
    if inner[0] == Nodetype.BASE and inner[1][0] in _NP_DTYPES:
        return np.array([_default(inner, v) for v in items], dtype=_NP_DTYPES[inner[1][0]])
    return [_default(inner, v) for v in items]


def build(msgtype: str, values: Optional[dict] = None) -> object:
    """A rosbags message of ``msgtype`` from a (nested) dict; missing fields get defaults."""
    store = typestore()
    if msgtype not in store.types:
        raise UnknownTypeError(msgtype)
    values = dict(values or {})
    _, fields = store.fielddefs[msgtype]
    kwargs = {name: _default(spec, values.pop(name, None)) for name, spec in fields}
    if values:
        raise KeyError(f"{msgtype} has no field(s) {sorted(values)}")
    return store.types[msgtype](**kwargs)


def serialize(msgtype: str, values: Optional[dict] = None) -> bytes:
    """CDR bytes of :func:`build` ``(msgtype, values)``, zero-padded to a multiple of 4.

    The padding is what a DDS subscriber (so a recorder) receives for the same
    message from another process (RTPS payloads are 4-byte aligned), so
    synthetic bags hold the bytes a recording would, and replay round-trips them.
    """
    data = bytes(typestore().serialize_cdr(build(msgtype, values), msgtype))
    return data + b"\0" * (-len(data) % 4)


def deserialize(msgtype: str, data: bytes) -> object:
    """A rosbags message from CDR bytes (UnknownTypeError if the type is unknown)."""
    store = typestore()
    if msgtype not in store.types:
        raise UnknownTypeError(msgtype)
    return store.deserialize_cdr(data, msgtype)
