"""The length sweep and its argument parsing."""

from __future__ import annotations

import pytest

from grasspixel.errors import InputError
from grasspixel.render.sweep import DEFAULT_LENGTHS_MM, parse_lengths, parse_rgb


def test_default_lengths_are_the_papers():
    assert len(DEFAULT_LENGTHS_MM) == 21 and DEFAULT_LENGTHS_MM[0] == 0.0 and DEFAULT_LENGTHS_MM[-1] == 15.0
    assert parse_lengths("0:15:0.75") == DEFAULT_LENGTHS_MM
    assert parse_lengths("0:15:5") == (0.0, 5.0, 10.0, 15.0)
    assert parse_lengths("7.5") == (7.5,)


@pytest.mark.parametrize("text", ["0:15", "0:15:0", "15:0:1", "a,b", "0;15", "", "0:15:-1", "-1,3", "0,16"])
def test_malformed_lengths(text):
    with pytest.raises(InputError, match="--lengths"):
        parse_lengths(text, max_length_mm=15.0)


@pytest.mark.parametrize("text", ["1,1", "1,1,0,0", "2.5,1,0", "-0.1,1,0", "nan,1,0", "r,g,b"])
def test_bad_colors(text):
    with pytest.raises(InputError, match="--green"):
        parse_rgb(text, "--green")
