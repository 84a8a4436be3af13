"""Files in and out, the one place for both.

Out: atomic writes; a result file is either the old one or the complete new one, never a torn
half (a killed run loses nothing already written).

In: :func:`read_input_bytes` opens only regular files (no devices, FIFOs or folders) and
refuses one larger than its limit before reading it; :func:`load_yaml` parses with libyaml's C
loader where present, rejects duplicate keys, aliases, nesting deeper than ``max_depth``,
documents of more than ``max_nodes`` nodes and mappings of more than ``max_keys`` keys,
checked on the event stream before any object is built; :func:`read_npz` / :func:`read_npy`
read the array headers (shape, dtype) before allocating anything, refuse sizes over their
limit and object arrays, and read only the members asked for. Errors are
:class:`ftnav.errors.InputError` (or the subclass the caller names) with file, field and
reason, and never quote the file's content.
"""

from __future__ import annotations

import math
import os
import stat
import tempfile
import zipfile
import zlib
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np
import yaml
from numpy.typing import NDArray

from ftnav.errors import InputError

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text", "read_input_bytes", "load_yaml",
           "read_npz", "read_npy", "MAX_YAML_BYTES", "MAX_YAML_DEPTH", "MAX_YAML_NODES", "MAX_YAML_KEYS",
           "MAX_NPZ_FILE_BYTES", "MAX_NPZ_ARRAY_BYTES", "MAX_NPZ_MEMBERS"]

MAX_YAML_BYTES = 16 * 2**20
"""Largest YAML file read (bytes): a scenario of 10^4 obstacles is about 0.6 MB."""
MAX_YAML_DEPTH = 32
"""Deepest nesting of lists and mappings in a YAML file (a scenario needs 5)."""
MAX_YAML_NODES = 500_000
"""Most scalars, lists and mappings in one YAML document."""
MAX_YAML_KEYS = 10_000
"""Most keys in one YAML mapping (a scenario's largest has about 30; long data are lists)."""

MAX_NPZ_FILE_BYTES = 512 * 2**20
"""Largest ``.npz`` / ``.npy`` file opened (bytes, as stored on disk)."""
MAX_NPZ_ARRAY_BYTES = 512 * 2**20
"""Most bytes of array data read from one ``.npz`` / ``.npy`` (all members read, uncompressed),
checked against the headers before anything is allocated or decompressed."""
MAX_NPZ_MEMBERS = 4096
"""Most members in one ``.npz`` archive."""

_NPY_KINDS = "biufU"
"""dtype kinds an array file may hold: bool, integers, floats and unicode strings (never object
arrays, structured records, bytes or dates)."""

_NODE_EVENTS = (yaml.ScalarEvent, yaml.SequenceStartEvent, yaml.MappingStartEvent)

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


def _check_regular(p: Path, field: str, max_bytes: int, error: type[InputError], what: str) -> None:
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
    _check_regular(p, field, max_bytes, error, what)
    try:
        with open(p, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as exc:
        raise error(str(p), field, f"cannot read: {exc.strerror or exc}") from None
    if len(data) > max_bytes:  # grew while we read it
        raise error(str(p), field, f"is more than the {max_bytes} bytes this reader accepts")
    return data


def load_yaml(text: str | bytes, source: str, field: str = "", *, error: type[InputError] = InputError,
              max_depth: int = MAX_YAML_DEPTH, max_nodes: int = MAX_YAML_NODES,
              max_keys: int = MAX_YAML_KEYS) -> Any:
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
        # per open collection: the number of children seen in it, or -1 for a sequence
        children: list[int] = []
        loader = _UniqueKeyLoader(text)
        try:
            while loader.check_event():
                ev = loader.get_event()
                if isinstance(ev, yaml.AliasEvent):
                    raise fail(ev.start_mark, "YAML aliases (*name) are not accepted")
                if children and children[-1] >= 0 and isinstance(ev, _NODE_EVENTS):
                    children[-1] += 1
                    if children[-1] > 2 * max_keys:
                        raise fail(ev.start_mark, f"a mapping of more than {max_keys} keys")
                if isinstance(ev, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
                    depth += 1
                    nodes += 1
                    children.append(0 if isinstance(ev, yaml.MappingStartEvent) else -1)
                    if depth > max_depth:
                        raise fail(ev.start_mark, f"nested more than {max_depth} levels deep")
                elif isinstance(ev, (yaml.SequenceEndEvent, yaml.MappingEndEvent)):
                    depth -= 1
                    children.pop()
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


def _read_npy_member(f: IO[bytes], fname: str, field: str, budget: int, kinds: str,
                     error: type[InputError]) -> NDArray[Any]:
    """One array from the ``.npy`` stream ``f``: its header first (shape, dtype), refused when
    it claims more than ``budget`` bytes, then exactly that many bytes read."""
    try:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
        else:
            raise error(fname, field, f"unsupported .npy format version {version}")
    except InputError:
        raise
    except (ValueError, SyntaxError, TypeError, OSError, EOFError, zipfile.BadZipFile, RecursionError,
            MemoryError, UnicodeDecodeError, KeyError, AttributeError) as exc:
        raise error(fname, field, f"not a valid .npy array header ({type(exc).__name__})") from None
    if dtype.hasobject or dtype.kind not in kinds or dtype.fields is not None or dtype.subdtype is not None:
        raise error(fname, field, f"dtype {dtype.str} is not accepted (object, record and byte-string "
                    "arrays are refused)")
    if any(int(n) < 0 for n in shape):
        raise error(fname, field, f"negative size in shape {shape}")
    count = math.prod(int(n) for n in shape)
    nbytes = count * dtype.itemsize
    if nbytes > budget:
        raise error(fname, field, f"shape {shape} of {dtype.str} is {nbytes} bytes, more than the "
                    f"{budget} left of this reader's limit")
    try:
        data = f.read(nbytes + 1)
    except (OSError, EOFError, zipfile.BadZipFile, ValueError, zlib.error) as exc:
        raise error(fname, field, f"array data unreadable ({type(exc).__name__})") from None
    if len(data) < nbytes:
        raise error(fname, field, f"truncated: {len(data)} of {nbytes} bytes of array data")
    if len(data) > nbytes:
        raise error(fname, field, "more bytes after the array data than its header states")
    arr = np.frombuffer(data, dtype=dtype, count=count)
    return arr.reshape(shape, order="F" if fortran else "C").copy()


def read_npz(path: str | os.PathLike[str], required: Sequence[str], optional: Sequence[str] | None = (), *,
             error: type[InputError] = InputError, max_file_bytes: int = MAX_NPZ_FILE_BYTES,
             max_array_bytes: int = MAX_NPZ_ARRAY_BYTES, kinds: str = _NPY_KINDS) -> dict[str, NDArray[Any]]:
    """The ``required`` and ``optional`` members of the ``.npz`` archive ``path`` (names without
    ``.npy``); ``optional=None`` reads every member.

    Before any array is allocated or decompressed: the file must be a regular file of at most
    ``max_file_bytes``, a zip of at most :data:`MAX_NPZ_MEMBERS` members, and the headers
    (shape, dtype) of the members read must together claim at most ``max_array_bytes``. Object,
    record and byte-string arrays are refused (never unpickled); members not asked for are never
    read. Errors are ``error(file, member, reason)``, one line, never quoting content.

    Returns
    -------
    dict of name -> array, in the archive's order.

    >>> import io, tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> np.savez(d / "w.npz", a=np.arange(3.0), b=np.zeros((2, 2)))
    >>> read_npz(d / "w.npz", ["a"])["a"].tolist()
    [0.0, 1.0, 2.0]
    >>> read_npz(d / "w.npz", ["a", "c"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ftnav.errors.InputError: .../w.npz: c: missing
    """
    p = Path(path)
    fname = str(p)
    _check_regular(p, "", max_file_bytes, error, "file")
    want = None if optional is None else [*required, *optional]
    out: dict[str, NDArray[Any]] = {}
    budget = max_array_bytes
    try:
        with zipfile.ZipFile(p) as zf:
            infos = zf.infolist()
            if len(infos) > MAX_NPZ_MEMBERS:
                raise error(fname, "", f"{len(infos)} members, more than the {MAX_NPZ_MEMBERS} accepted")
            members = {}
            for info in infos:
                name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
                members.setdefault(name, info)
            for name in required:
                if name not in members:
                    raise error(fname, name, "missing")
            names = [n for n in members if want is None or n in want]
            for name in names:
                info = members[name]
                if info.flag_bits & 0x1:
                    raise error(fname, name, "encrypted members are not read")
                with zf.open(info) as f:
                    arr = _read_npy_member(f, fname, name, budget, kinds, error)
                budget -= arr.nbytes
                out[name] = arr
    except InputError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError, zlib.error,
            NotImplementedError, RuntimeError, UnicodeDecodeError) as exc:
        raise error(fname, "", f"not a readable .npz archive ({type(exc).__name__})") from None
    return out


def read_npy(path: str | os.PathLike[str], field: str = "", *, error: type[InputError] = InputError,
             max_file_bytes: int = MAX_NPZ_FILE_BYTES, max_array_bytes: int = MAX_NPZ_ARRAY_BYTES,
             kinds: str = _NPY_KINDS) -> NDArray[Any]:
    """The one array of the ``.npy`` file ``path``, with the checks of :func:`read_npz`.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> np.save(d / "a.npy", np.array([[1, 2]]))
    >>> read_npy(d / "a.npy").tolist()
    [[1, 2]]
    """
    p = Path(path)
    fname = str(p)
    _check_regular(p, field, max_file_bytes, error, "file")
    try:
        with open(p, "rb") as f:
            return _read_npy_member(f, fname, field, max_array_bytes, kinds, error)
    except OSError as exc:
        raise error(fname, field, f"cannot read: {exc.strerror or exc}") from None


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
