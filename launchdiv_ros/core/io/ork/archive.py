"""The file of an OpenRocket design: a zip holding ``rocket.ork``, gzip-compressed or plain
XML, unpacked within limits.MAX_ORK_XML_BYTES and parsed with the standard library; a document
type or entity declaration is refused (no design has one, and entity expansion is how a small
XML file becomes a huge one)."""

from __future__ import annotations

import gzip
import io
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from launchdiv_ros.core import limits
from launchdiv_ros.core.errors import InputError, printable
from launchdiv_ros.core.io.files import read_input_bytes


def unpack(data: bytes, shown: str) -> bytes:
    limit = limits.MAX_ORK_XML_BYTES
    too_big = (f"{shown}: the design's XML is larger than {limit} bytes "
               f"({limit / 2**20:g} MiB) once unpacked")
    if data[:4] == b"PK\x03\x04":
        try:
            with zipfile.ZipFile(io.BytesIO(data)) as archive:
                names = archive.namelist()
                member = ("rocket.ork" if "rocket.ork" in names else
                          next((n for n in names if n.lower().endswith((".ork", ".xml"))), None))
                if member is None:
                    raise InputError(f"{shown}: a zip archive without rocket.ork: not an "
                                     "OpenRocket design")
                with archive.open(member) as stream:
                    xml = stream.read(limit + 1)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, RuntimeError,
                EOFError, OSError, ValueError) as err:
            raise InputError(f"{shown}: not a readable zip archive ({printable(str(err), 100)})"
                             ) from None
    elif data[:2] == b"\x1f\x8b":
        try:
            xml = gzip.GzipFile(fileobj=io.BytesIO(data)).read(limit + 1)
        except (OSError, EOFError) as err:
            raise InputError(f"{shown}: not readable gzip data ({printable(str(err), 100)})"
                             ) from None
    else:
        xml = data
    if len(xml) > limit:
        raise InputError(too_big)
    return xml


def read_ork_xml(path: str | Path) -> ET.Element:
    """The ``<openrocket>`` root element of the design ``path`` (zip, gzip or plain XML), the
    saved simulations' flight data dropped as it is read. InputError on a file that is not a
    readable OpenRocket design."""
    shown = printable(str(path), 200)
    data = read_input_bytes(path, limits.MAX_ORK_FILE_BYTES, "OpenRocket design")
    xml = unpack(data, shown)
    head = xml[:4096].lower()
    if b"<!doctype" in xml.lower() or b"<!entity" in head:
        raise InputError(f"{shown}: the XML declares a document type or entities; an "
                         "OpenRocket design has none")
    try:
        root = None
        for _, elem in ET.iterparse(io.BytesIO(xml), events=("end",)):
            if elem.tag in ("databranch", "datapoint"):
                elem.clear()  # the flight data of saved simulations: not needed, often MBs
            root = elem
    except ET.ParseError as err:
        raise InputError(f"{shown}: not valid XML ({printable(str(err), 120)})") from None
    if root is None or root.tag != "openrocket" or root.find("rocket") is None:
        raise InputError(f"{shown}: not an OpenRocket design (no <openrocket><rocket>)")
    return root
