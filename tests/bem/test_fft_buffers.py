"""bem._runtime.fft: the buffered product with a Fourier multiplier against scipy.fft's public functions,
in both precisions, on one and two threads, and the fallback to the public functions when pocketfft's
binding is missing or unusable."""

import numpy as np
import pytest
import scipy.fft as sfft

from bem._runtime import fft


def _case(shape, dtype, seed=0):
    rng = np.random.default_rng(seed)
    x = rng.standard_normal(shape).astype(dtype)
    ctype = np.complex64 if dtype == np.float32 else np.complex128
    spec_shape = (shape[0], shape[1] // 2 + 1)
    mult = (rng.standard_normal(spec_shape) + 1j * rng.standard_normal(spec_shape)).astype(ctype)
    return x, mult, np.empty(spec_shape, dtype=ctype), np.empty(shape, dtype=dtype)


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("shape", [(6, 5), (8, 8), (7, 4), (33, 20)])
def test_buffered_product_is_the_public_one(shape, dtype, workers):
    x, mult, spec, out = _case(shape, dtype)
    keep = x.copy()
    fft.spectral_multiply(x, mult, spec, out, workers)
    ref = sfft.irfft2(sfft.rfft2(x) * mult, s=shape)
    eps = np.finfo(dtype).eps
    np.testing.assert_allclose(out, ref, rtol=0, atol=20 * eps * np.abs(ref).max())
    np.testing.assert_array_equal(x, keep)
    # a real multiplier (a symmetric operator's) broadcasts the same way
    fft.spectral_multiply(x, mult.real.copy(), spec, out, workers)
    ref = sfft.irfft2(sfft.rfft2(x) * mult.real, s=shape)
    np.testing.assert_allclose(out, ref, rtol=0, atol=20 * eps * np.abs(ref).max())


def test_without_a_usable_binding_the_public_functions_give_the_same_product(monkeypatch):
    x, mult, spec, out = _case((10, 7), np.float64, seed=1)
    fft.spectral_multiply(x, mult, spec, out)
    buffered = out.copy()
    monkeypatch.setattr(fft, "_pocketfft", None)
    assert not fft._binding_works()
    monkeypatch.setattr(fft, "BUFFERED", None)
    fft.spectral_multiply(x, mult, spec, out)
    assert fft.BUFFERED is False
    np.testing.assert_allclose(out, buffered, rtol=0, atol=1e-13 * np.abs(buffered).max())


def test_a_binding_that_gives_another_result_is_not_used(monkeypatch):
    class Wrong:
        """A binding whose inverse forgets the normalisation."""

        r2c = staticmethod(fft._pocketfft.r2c)
        c2c = staticmethod(lambda a, axes, forward, inorm, out, nthreads: fft._pocketfft.c2c(
            a, axes=axes, forward=forward, inorm=0, out=out, nthreads=nthreads))
        c2r = staticmethod(fft._pocketfft.c2r)

    monkeypatch.setattr(fft, "_pocketfft", Wrong)
    assert not fft._binding_works()


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("columns", [1, 3, 9])
def test_inverse_of_a_stack_with_cut_columns_is_irfft2(dtype, columns):
    rng = np.random.default_rng(5)
    ctype = np.complex64 if dtype == np.float32 else np.complex128
    spec = (rng.standard_normal((3, 12, 9)) + 1j * rng.standard_normal((3, 12, 9))).astype(ctype)
    spec[..., columns:] = 0.0
    ref = sfft.irfft2(spec, s=(12, 16), axes=(1, 2))
    out = np.empty((3, 12, 16), dtype=dtype)
    fft.inverse_into(spec.copy(), out, columns, workers=2)
    np.testing.assert_allclose(out, ref, rtol=0, atol=20 * np.finfo(dtype).eps * np.abs(ref).max())


@pytest.mark.skipif(fft._pocketfft is None, reason="this scipy has no pocketfft binding")
def test_the_binding_of_this_scipy_passes_its_check_and_is_used(monkeypatch):
    # the check accepts the binding (a wrong pass or axis in the buffered product would make it fall back),
    # and then the public functions, which allocate, are never called
    assert fft._binding_works()

    def public(*args):
        raise AssertionError("the public functions ran although the binding works")

    monkeypatch.setattr(fft, "_public", public)
    monkeypatch.setattr(fft, "BUFFERED", None)
    x, mult, spec, out = _case((12, 10), np.float32, seed=2)
    fft.spectral_multiply(x, mult, spec, out)
    assert fft.BUFFERED is True
    np.testing.assert_allclose(out, sfft.irfft2(sfft.rfft2(x) * mult, s=x.shape), rtol=0, atol=1e-5)
