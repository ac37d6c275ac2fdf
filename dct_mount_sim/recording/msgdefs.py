"""Message definitions for MCAP schemas, the way ``ros2 bag record -s mcap`` stores them.

A rosbag2 MCAP file carries, per message type, one Schema record with encoding
``ros2msg`` whose data is the *complete message definition*:

* the root type's ``.msg`` text, verbatim;
* then, for every type it depends on (recursively, each type once, depth first,
  the dependencies of one ``.msg`` visited in sorted order of their ``pkg/Type``
  names, as rosbag2's ``LocalMessageDefinitionSource`` does), the separator
  ``"\\n" + "=" * 80 + "\\nMSG: pkg/Type\\n"`` followed by that type's ``.msg`` text.

``builtin_interfaces/Time`` and ``builtin_interfaces/Duration`` are ordinary
dependencies here (ROS 2 has no ``time``/``duration`` primitives).

The type hash (``RIHS01_<64 hex>``, REP 2011) is read from the type description
``.json`` file that rosidl installs next to each ``.msg`` file
(``share/<pkg>/msg/<Type>.json``, key ``type_hashes``: the entry whose ``type_name``
is the root type); the generated Python classes of Jazzy do not carry it. When that
file is missing the hash is left empty (``""``) and the bag then carries an empty
``topic_type_hash`` / ``type_description_hash``, as rosbag2 does for a type without a
description.

``.msg`` files are looked up in the ament index (``AMENT_PREFIX_PATH``, via
``ament_index_python``) and, as a fallback that matters for pip-installed ROS wheels
(no ``AMENT_PREFIX_PATH``), in ``<sys.prefix>/share/<pkg>/``.
"""

from __future__ import annotations

import functools
import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

SEPARATOR = "=" * 80
"""Line between two definitions in a ``ros2msg`` schema (80 ``=`` characters)."""

# .msg primitive types (rosbag2's list, plus wstring which rosbag2 forgets).
PRIMITIVE_TYPES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string", "wstring",
    }
)

# A field or constant line: type (optionally with array brackets) then whitespace.
# Same matching rule as rosbag2's MSG_FIELD_TYPE_REGEX, applied line by line.
_FIELD_TYPE_RE = re.compile(r"^\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
MAX_DEPTH = 50
"""Maximum nesting depth followed before the definition is declared recursive."""


class MessageDefinitionError(LookupError):
    """A message type name is malformed or its ``.msg`` file cannot be found."""


@dataclass(frozen=True)
class TypeName:
    """A parsed ROS interface type name.

    Attributes
    ----------
    package : str
        Package, e.g. ``"geometry_msgs"``.
    namespace : str
        Interface kind folder, ``"msg"`` for messages.
    name : str
        Type, e.g. ``"Vector3Stamped"``.
    """

    package: str
    namespace: str
    name: str

    @property
    def full(self) -> str:
        """``pkg/msg/Type`` form (MCAP schema name, rosbag2 topic type)."""
        return f"{self.package}/{self.namespace}/{self.name}"

    @property
    def short(self) -> str:
        """``pkg/Type`` form (used in ``.msg`` fields and ``MSG:`` separator lines)."""
        return f"{self.package}/{self.name}"


def parse_type_name(type_name: str) -> TypeName:
    """Parse ``pkg/msg/Type`` or ``pkg/Type`` into a :class:`TypeName`.

    Parameters
    ----------
    type_name : str
        Type name, e.g. ``"sensor_msgs/msg/JointState"``.

    Returns
    -------
    TypeName

    Raises
    ------
    MessageDefinitionError
        If the name is not of either form.
    """
    m = _TYPE_RE.match(type_name or "")
    if m is None:
        raise MessageDefinitionError(
            f"message type {type_name!r}: not of the form pkg/msg/Type or pkg/Type"
        )
    return TypeName(m.group(1), m.group(2) or "msg", m.group(3))


def _share_dirs(package: str) -> list[Path]:
    """Candidate ``share/<package>`` folders, ament index first."""
    dirs: list[Path] = []
    try:
        from ament_index_python import get_package_share_directory

        dirs.append(Path(get_package_share_directory(package)))
    except Exception:  # noqa: BLE001 - no AMENT_PREFIX_PATH or package not indexed
        pass
    for prefix in (sys.prefix, sys.base_prefix):
        dirs.append(Path(prefix) / "share" / package)
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share" / package)
    return dirs


def find_interface_file(type_name: str, suffix: str = ".msg") -> Path:
    """Locate the installed interface file of a type.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` or ``pkg/Type``.
    suffix : str
        File extension, ``".msg"``, ``".json"`` or ``".idl"``.

    Returns
    -------
    pathlib.Path
        Existing file ``<share>/<pkg>/<namespace>/<Type><suffix>``.

    Raises
    ------
    MessageDefinitionError
        If no such file is installed.
    """
    t = parse_type_name(type_name)
    tried = []
    for share in _share_dirs(t.package):
        path = share / t.namespace / f"{t.name}{suffix}"
        if path.is_file():
            return path
        tried.append(str(path))
    raise MessageDefinitionError(
        f"message type {type_name!r}: no {suffix} file found (looked in {', '.join(dict.fromkeys(tried))})"
    )


@functools.cache
def msg_text(type_name: str) -> str:
    """The installed ``.msg`` text of one type, verbatim.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` or ``pkg/Type``.

    Returns
    -------
    str
    """
    return find_interface_file(type_name, ".msg").read_text(encoding="utf-8")


def msg_dependencies(text: str, package: str) -> list[str]:
    """Types referenced by the fields of one ``.msg`` text.

    Parameters
    ----------
    text : str
        ``.msg`` file content.
    package : str
        Package of that file: unqualified types (``Vector3``) belong to it.

    Returns
    -------
    list of str
        Sorted, unique ``pkg/Type`` names (primitive types excluded).
    """
    deps: set[str] = set()
    for line in text.splitlines():
        m = _FIELD_TYPE_RE.match(line)
        if m is None:
            continue
        field_type = m.group(1)
        if field_type in PRIMITIVE_TYPES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


@functools.cache
def full_text(type_name: str) -> str:
    """Complete ``ros2msg`` definition of a type, as stored in a rosbag2 MCAP schema.

    Parameters
    ----------
    type_name : str
        Root type, ``pkg/msg/Type``.

    Returns
    -------
    str
        Root ``.msg`` text, then ``"\\n" + "=" * 80 + "\\nMSG: pkg/Type\\n" + text`` for
        every dependency (recursively, each once).

    Raises
    ------
    MessageDefinitionError
        If the type or one of its dependencies has no installed ``.msg`` file, or the
        definition nests deeper than :data:`MAX_DEPTH`.
    """
    root = parse_type_name(type_name)
    seen: set[str] = set()

    def append(t: TypeName, depth: int) -> str:
        if depth <= 0:
            raise MessageDefinitionError(
                f"message type {type_name!r}: definition nests deeper than {MAX_DEPTH} levels"
            )
        text = msg_text(t.full)
        parts = [text]
        for dep in msg_dependencies(text, t.package):
            if dep in seen:
                continue
            seen.add(dep)
            dep_t = parse_type_name(dep)
            parts.append(f"\n{SEPARATOR}\nMSG: {dep_t.short}\n")
            parts.append(append(dep_t, depth - 1))
        return "".join(parts)

    return append(root, MAX_DEPTH)


@functools.cache
def type_hash(type_name: str) -> str:
    """REP 2011 type hash of a message type.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``.

    Returns
    -------
    str
        ``"RIHS01_<64 lowercase hex>"``, or ``""`` when no type description file is
        installed for the type.
    """
    t = parse_type_name(type_name)
    try:
        path = find_interface_file(t.full, ".json")
    except MessageDefinitionError:
        return ""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return ""
    for entry in doc.get("type_hashes", []):
        if entry.get("type_name") == t.full and str(entry.get("hash_string", "")).startswith("RIHS01_"):
            return entry["hash_string"]
    return ""


def schema_for(type_name: str) -> tuple[str, str, bytes]:
    """MCAP schema triple of a type.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``.

    Returns
    -------
    name : str
        Schema name, ``pkg/msg/Type``.
    encoding : str
        ``"ros2msg"``.
    data : bytes
        UTF-8 of :func:`full_text`.
    """
    t = parse_type_name(type_name)
    return t.full, "ros2msg", full_text(t.full).encode("utf-8")


def get_message_class(type_name: str):
    """Python class of a message type (``rosidl_runtime_py.utilities.get_message`` equivalent).

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type``.

    Returns
    -------
    type
        The generated message class, e.g. ``geometry_msgs.msg.Vector3Stamped``.

    Raises
    ------
    MessageDefinitionError
        If the package's Python module or the class is not installed.
    """
    try:
        from rosidl_runtime_py.utilities import get_message  # type: ignore[import-not-found]
    except ImportError:
        get_message = None
    t = parse_type_name(type_name)
    if get_message is not None:
        try:
            return get_message(t.full)
        except (AttributeError, ModuleNotFoundError, ValueError):
            pass
    import importlib

    try:
        module = importlib.import_module(f"{t.package}.{t.namespace}")
        return getattr(module, t.name)
    except (ImportError, AttributeError) as exc:
        raise MessageDefinitionError(
            f"message type {type_name!r}: no Python message class installed ({exc})"
        ) from None
