"""The CLI's one-line notice while numba compiles simthrow's kernels (simthrow.cli.notices)."""

import io

import numba
import numpy as np

from simthrow.cli.notices import COMPILE_MESSAGE, compile_notice


def fresh_kernel(module: str):
    """A new numba function, never compiled, defined as if in ``module``."""
    def twice(x):
        return 2.0 * x

    twice.__module__ = module
    return numba.njit(cache=False)(twice)


def test_one_line_when_numba_compiles_a_simthrow_function_and_none_when_it_is_compiled():
    first, second = fresh_kernel("simthrow.optimize.fake"), fresh_kernel("simthrow.optimize.fake")
    out = io.StringIO()
    with compile_notice(out):
        assert first(1.5) == 3.0
        assert second(np.float64(2.0)) == 4.0  # a second compile: no second line
    assert out.getvalue() == COMPILE_MESSAGE + "\n"
    again = io.StringIO()
    with compile_notice(again):
        assert first(2.5) == 5.0  # already compiled for float64: numba does not compile again
    assert again.getvalue() == ""


def test_no_notice_for_functions_outside_simthrow_or_after_the_block():
    other = fresh_kernel("someone_else")
    out = io.StringIO()
    with compile_notice(out):
        other(1.0)
    later = fresh_kernel("simthrow.optimize.fake")
    later(1.0)  # compiled after the block: the listener is gone
    assert out.getvalue() == ""
