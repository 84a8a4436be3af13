"""Files in and out, the one place for both.

Out: atomic writes; a result file is either the old one or the complete new one, never a torn
half (a killed run loses nothing already written).

In: :func:`read_input_bytes` opens only regular files (no devices, FIFOs or folders) and
refuses one larger than its limit before reading it; :func:`load_yaml` parses with libyaml's C
loader where present, rejects duplicate keys, aliases, nesting deeper than ``max_depth`` and
documents of more than ``max_nodes`` nodes, checked on the event stream before any object is
built. Errors are :class:`ftnav.errors.InputError` (or the subclass the caller names) with file,
field and reason, and never quote the file's content.
"""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml

from ftnav.errors import InputError

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text", "read_input_bytes", "load_yaml",
           "MAX_YAML_BYTES", "MAX_YAML_DEPTH", "MAX_YAML_NODES"]

MAX_YAML_BYTES = 16 * 2**20
"""Largest YAML file read (bytes): a scenario of 10^4 obstacles is about 0.6 MB."""
MAX_YAML_DEPTH = 32
"""Deepest nesting of lists and mappings in a YAML file (a scenario needs 5)."""
MAX_YAML_NODES = 500_000
"""Most scalars, lists and mappings in one YAML document."""

_Loader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _UniqueKeyLoader(_Loader):  # type: ignore[misc, valid-type]
    """The safe loader (C where present) that rejects a key given twice in one mapping."""

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                dup = key in seen
            except TypeError:
                continue  # an unhashable key: the base class reports it
            if dup:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r} (the earlier value would be silently replaced)",
                    key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def read_input_bytes(path: str | os.PathLike[str], field: str, max_bytes: int,
                     error: type[InputError] = InputError, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    Raises ``error(path, field, reason)`` when the file is missing, not a regular file (a
    folder, a device such as ``/dev/zero``, a FIFO), larger than ``max_bytes`` or unreadable.

    >>> read_input_bytes("/dev/zero", "world.map.file", 1024)
    Traceback (most recent call last):
    ...
    ftnav.errors.InputError: /dev/zero: world.map.file: is not a regular file (a device, FIFO or socket)
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise error(str(p), field, f"{what} not found") from None
    except OSError as exc:
        raise error(str(p), field, f"cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(str(p), field, "is a folder, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise error(str(p), field, "is not a regular file (a device, FIFO or socket)")
    if st.st_size > max_bytes:
        raise error(str(p), field, f"is {st.st_size} bytes, more than the {max_bytes} this reader accepts")
    try:
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise error(str(p), field, f"cannot read: {exc.strerror or exc}") from None
    if len(data) > max_bytes:  # grew while we read it
        raise error(str(p), field, f"is more than the {max_bytes} bytes this reader accepts")
    return data


def load_yaml(text: str | bytes, source: str, field: str = "", *, error: type[InputError] = InputError,
              max_depth: int = MAX_YAML_DEPTH, max_nodes: int = MAX_YAML_NODES) -> Any:
    r"""Parse one YAML document safely (see the module docstring); ``field`` names what is
    parsed in the error (``""`` for a whole file).

    >>> load_yaml("a: 1\nb: [2, 3]\n", "x.yaml")
    {'a': 1, 'b': [2, 3]}
    >>> load_yaml("goal: 1\ngoal: 2\n", "x.yaml")
    Traceback (most recent call last):
    ...
    ftnav.errors.InputError: x.yaml: line 2: duplicate key 'goal' (the earlier value would be silently replaced)
    >>> load_yaml("[" * 100 + "]" * 100, "x.yaml")
    Traceback (most recent call last):
    ...
    ftnav.errors.InputError: x.yaml: line 1: nested more than 32 levels deep
    """
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError:
            raise error(source, field, "not UTF-8 text") from None

    def fail(mark: Any, reason: str) -> InputError:
        # the line is the field of a whole file; with a named field it leads the reason
        line = f"line {mark.line + 1}" if mark is not None else ""
        if field:
            return error(source, field, f"{line}: {reason}" if line else reason)
        return error(source, line, reason)

    try:
        depth = nodes = 0
        loader = _UniqueKeyLoader(text)
        try:
            while loader.check_event():
                ev = loader.get_event()
                if isinstance(ev, yaml.AliasEvent):
                    raise fail(ev.start_mark, "YAML aliases (*name) are not accepted")
                if isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                    depth += 1
                    nodes += 1
                    if depth > max_depth:
                        raise fail(ev.start_mark, f"nested more than {max_depth} levels deep")
                elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                    depth -= 1
                elif isinstance(ev, yaml.ScalarEvent):
                    nodes += 1
                if nodes > max_nodes:
                    raise fail(ev.start_mark, f"more than {max_nodes} YAML nodes")
        finally:
            loader.dispose()
        loader = _UniqueKeyLoader(text)
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or "syntax error"
        if "nesting depth" in problem:  # libyaml's own limit, reached before ours
            problem = f"nested more than {max_depth} levels deep"
        elif "duplicate key" not in problem:
            problem = f"invalid YAML: {problem}"
        raise fail(mark, problem) from None
    except (RecursionError, MemoryError):
        raise error(source, field, "YAML too large or too deeply nested to read") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise error(source, field, f"invalid value: {str(exc).splitlines()[0][:120]}") from None


@contextmanager
def atomic_path(path: str | os.PathLike[str], suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` (with ordinary
    file permissions), on any error it is removed and ``path`` is untouched.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "a.txt") as tmp:
    ...     _ = tmp.write_text("hello")
    >>> (d / "a.txt").read_text()
    'hello'
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; results are ordinary files
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (flushed to disk before the rename)."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))
