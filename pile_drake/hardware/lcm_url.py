"""LCM URLs, parsed and checked before a socket is opened (no Drake).

LCM itself accepts ``udpm://999.1.1.1:7667`` and then never delivers a message; here
the address must be an IPv4 multicast group (224.0.0.0/4: a unicast address is not
what ``udpm`` means), the port 1-65535 and ``ttl`` 0-255, so a typo is an error that
says so instead of a robot that never answers.
"""

from __future__ import annotations

import ipaddress
from urllib.parse import parse_qs, urlsplit


def check_lcm_url(url: str, what: str = "--lcm-url") -> str:
    """``url`` unchanged if it is ``memq://`` or a well-formed ``udpm://GROUP:PORT[?ttl=N]``;
    else a one-line ValueError naming ``what`` and the part that is wrong."""
    if url.startswith("memq://"):
        return url
    usage = f"{what} must be udpm://GROUP:PORT?ttl=N (a multicast group, 224.0.0.0 to 239.255.255.255) or memq://"
    if not url.startswith("udpm://"):
        raise ValueError(f"{usage}, got {url!r}")
    parts = urlsplit(url)
    try:
        host, port = parts.hostname, parts.port
    except ValueError as err:  # a port that is not a number, or out of range
        raise ValueError(f"{what} {url!r}: {err}") from None
    if not host or port is None:
        raise ValueError(f"{usage}, got {url!r} (no address or no port)")
    try:
        address = ipaddress.IPv4Address(host)
    except ValueError:
        raise ValueError(f"{what} {url!r}: {host!r} is not an IPv4 address") from None
    if not address.is_multicast:
        raise ValueError(f"{what} {url!r}: {host} is not a multicast group (224.0.0.0 to 239.255.255.255)")
    if not 1 <= port <= 65535:
        raise ValueError(f"{what} {url!r}: port {port} is not in 1-65535")
    query = parse_qs(parts.query, keep_blank_values=True)
    unknown = sorted(set(query) - {"ttl", "recv_buf_size"})
    if unknown:
        raise ValueError(f"{what} {url!r}: unknown option {unknown[0]!r} (LCM knows ttl and recv_buf_size)")
    for key, hi in (("ttl", 255), ("recv_buf_size", 2**31 - 1)):
        if key in query:
            text = query[key][-1]
            if len(query[key]) > 1 or not text.isdigit() or not 0 <= int(text) <= hi:
                raise ValueError(f"{what} {url!r}: {key} must be one integer in 0-{hi}, got {query[key]!r}")
    return url
