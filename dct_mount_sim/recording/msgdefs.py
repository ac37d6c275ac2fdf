"""Message types of a bag: definitions and type hashes from ``rosbags``' type store, classes from rclpy.

The MCAP schema of a type (encoding ``ros2msg``: the type's fields, then every type it depends
on after a line of 80 ``=`` and ``MSG: pkg/Type``) and its type hash (``RIHS01_<64 hex>``,
REP 2011) come from ``rosbags``' ROS 2 Jazzy type store (``Typestore.generate_msgdef``,
``Typestore.hash_rihs01``), the same store that ``rosbags.rosbag2.Writer`` uses. A type that
store does not know (a package of the user's) is read from its installed ``.msg`` file and the
``.msg`` files of the types it uses (``rosbags.typesys.get_types_from_msg``) and registered
first. ``.msg`` files are looked up in the ament index (``AMENT_PREFIX_PATH``, via
``ament_index_python``) and in ``<sys.prefix>/share/<pkg>/`` (where pip-installed ROS wheels
put them).
"""

from __future__ import annotations

import functools
import os
import re
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_RE = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")
MAX_TYPES = 500
"""Most types registered from ``.msg`` files for one root type (a bound on a runaway lookup)."""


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


_STORE = None
_STORE_LOCK = threading.Lock()


def typestore():
    """The process's ``rosbags`` type store (ROS 2 Jazzy), created on first use."""
    global _STORE
    with _STORE_LOCK:
        if _STORE is None:
            from rosbags.typesys import Stores, get_typestore

            _STORE = get_typestore(Stores.ROS2_JAZZY)
        return _STORE


def _referenced_types(fielddef) -> set[str]:
    """``pkg/msg/Type`` names inside one field definition tuple of a ``rosbags`` type."""
    out: set[str] = set()
    stack = [fielddef]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            if "/" in item:
                out.add(item)
        elif isinstance(item, (tuple, list)):
            stack.extend(item)
    return out


def typestore_with(type_name: str):
    """The type store, with ``type_name`` and what it uses registered.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` or ``pkg/Type``.

    Returns
    -------
    rosbags.typesys.store.Typestore

    Raises
    ------
    MessageDefinitionError
        Malformed name, or a type neither in the store nor installed as a ``.msg`` file.
    """
    from rosbags.typesys import get_types_from_msg
    from rosbags.typesys.base import TypesysError

    full = parse_type_name(type_name).full
    store = typestore()
    with _STORE_LOCK:
        if full in store.fielddefs:
            return store
        found: dict = {}
        pending = [full]
        while pending:
            name = pending.pop()
            if name in found or name in store.fielddefs:
                continue
            if len(found) >= MAX_TYPES:
                raise MessageDefinitionError(f"message type {type_name!r}: uses more than {MAX_TYPES} types")
            try:
                types = get_types_from_msg(msg_text(name), parse_type_name(name).full)
            except TypesysError as exc:
                raise MessageDefinitionError(f"message type {name!r}: {exc}") from None
            found.update(types)
            for _consts, fields in types.values():
                for _fname, fdef in fields:
                    pending.extend(_referenced_types(fdef))
        store.register(found)
    return store


def definition(type_name: str) -> tuple[str, str]:
    """Complete ``ros2msg`` definition and ``RIHS01_...`` hash of a type (from ``rosbags``).

    Raises
    ------
    MessageDefinitionError
        See :func:`typestore_with`.
    """
    full = parse_type_name(type_name).full
    store = typestore_with(full)
    text, _ = store.generate_msgdef(full, ros_version=2)
    return text, store.hash_rihs01(full)


def hash_of_definition(type_name: str, text: str) -> str:
    """``RIHS01_...`` hash of a type given its complete ``ros2msg`` definition (the schema text
    of a bag), for a type that is not installed.

    Raises
    ------
    MessageDefinitionError
        If the text does not define the type completely.
    """
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    from rosbags.typesys.base import TypesysError

    full = parse_type_name(type_name).full
    store = get_typestore(Stores.EMPTY)
    try:
        store.register(get_types_from_msg(text, full))
        return store.hash_rihs01(full)
    except (TypesysError, KeyError) as exc:
        raise MessageDefinitionError(f"message type {type_name!r}: definition incomplete ({exc})") from None


def schema_for(type_name: str) -> tuple[str, str, bytes]:
    """MCAP schema triple of a type: ``(pkg/msg/Type, "ros2msg", definition bytes)``."""
    full = parse_type_name(type_name).full
    return full, "ros2msg", definition(full)[0].encode("utf-8")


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
