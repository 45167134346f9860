"""LCM URLs checked before a socket opens (pile_drake.hardware.lcm_url): a typo is an
error naming what is wrong, not a robot that never answers."""

import pytest

from pile_drake.hardware.lcm_url import check_lcm_url


@pytest.mark.parametrize(
    "url", ["memq://", "udpm://239.255.76.67:7667", "udpm://239.1.2.3:7667?ttl=0", "udpm://224.0.0.1:1?ttl=255"]
)
def test_good_urls_pass_unchanged(url):
    assert check_lcm_url(url) == url


@pytest.mark.parametrize(
    "url, message",
    [
        ("http://x", "must be udpm://GROUP:PORT"),
        ("udpm://999.1.1.1:7667", "'999.1.1.1' is not an IPv4 address"),
        ("udpm://10.0.0.1:7667", "10.0.0.1 is not a multicast group"),
        ("udpm://239.255.76.67", "no address or no port"),
        ("udpm://239.255.76.67:70000", "out of range"),
        ("udpm://239.255.76.67:7667?ttl=abc", "ttl must be one integer in 0-255"),
        ("udpm://239.255.76.67:7667?ttl=300", "ttl must be one integer"),
        ("udpm://239.255.76.67:7667?tll=0", "unknown option 'tll'"),
    ],
)
def test_bad_urls_are_one_line_errors(url, message):
    with pytest.raises(ValueError, match=message):
        check_lcm_url(url)
