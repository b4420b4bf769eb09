"""Bad input from the person running a tool, below the commands so that the runners
(:mod:`gcs_tools.runners`) raise the same error the commands report (exit 2): :class:`UsageError`,
and the ``--signing-key`` file read (:func:`load_signing_key`)."""

from __future__ import annotations


class UsageError(ValueError):
    """Bad arguments detected after parsing (exit 2)."""


def load_signing_key(path) -> bytes | None:
    """The key in the file ``path`` (None for None); UsageError when it holds none or is bad."""
    if path is None:
        return None
    from sitl_common.signing import KeyFileError, load_key

    try:
        key = load_key(path)
    except (KeyFileError, OSError) as exc:
        raise UsageError(f"--signing-key: {exc}") from None
    if key is None:
        raise UsageError(f"--signing-key {path}: no key in it (sitl-gcs keygen {path} writes one)")
    return key


__all__ = ["UsageError", "load_signing_key"]
