"""A first look at a URDF file when a task is read: well-formed XML with a ``<robot>`` of links and joints."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from wmppi.config import ConfigError

__all__ = ["check_urdf"]


def check_urdf(path: str | Path, source: str, field: str) -> None:
    """Raise :class:`ConfigError` naming ``source``, ``field`` and the file with the reason the URDF is unusable.

    Checks what a URDF importer needs before anything is built: readable, well-formed XML, a root element
    ``<robot>``, at least one ``<link>``, named links, and joints whose parent and child are links of the file.
    Limits, inertias and meshes are left to the importer (``wmppi check`` reads them with :mod:`wmppi.robot`).
    """
    path = Path(path)

    def fail(why):
        raise ConfigError(f"{source}: field '{field}': {path}: {why}")

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        fail(f"not well-formed XML: {e}")
    except OSError as e:
        fail(f"cannot be read: {e}")
    if root.tag != "robot":
        fail(f"has no <robot> element: the root element is <{root.tag}> (a URDF file holds one <robot name=...> "
             f"with its <link> and <joint> elements)")
    links = root.findall("link")
    if not links:
        fail("<robot> has no <link> element")
    names = [link.get("name") for link in links]
    if any(not n for n in names):
        fail("a <link> has no name")
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        fail(f"links named twice: {', '.join(duplicates)}")
    known = set(names)
    for joint in root.findall("joint"):
        name = joint.get("name")
        if not name:
            fail("a <joint> has no name")
        for end in ("parent", "child"):
            element = joint.find(end)
            link = None if element is None else element.get("link")
            if link is None:
                fail(f"joint {name!r} has no <{end} link=...>")
            if link not in known:
                fail(f"joint {name!r}: {end} link {link!r} is not a <link> of the file")
