"""Reading model metadata files with errors that say what is wrong."""

from __future__ import annotations

import json
from pathlib import Path


def read_json(path, what: str, expected_format: str | None = None) -> dict:
    """The JSON document at ``path``: FileNotFoundError if missing, ValueError if it is
    not valid JSON or (with ``expected_format``) not of that format."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {str(path)!r} does not exist")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{what} {str(path)!r} is truncated or corrupt (not valid JSON: {err})") from None
    if expected_format is not None and doc.get("format") != expected_format:
        raise ValueError(f"{str(path)!r} is not a {expected_format} file (format {doc.get('format')!r})")
    return doc
