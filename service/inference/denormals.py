"""Flush-to-zero / denormals-are-zero around a call (see service.inference.onnx_policy's doc)."""

from __future__ import annotations

import ctypes
import platform
import sys
import threading

import numpy as np


class DenormalFlush:
    """Flush-to-zero and denormals-are-zero (MXCSR bits 15 and 6) around a call, in one thread.

    Through the C library's fegetenv/fesetenv (x86-64 glibc: fenv_t is the 28-byte x87
    environment followed by the 32-bit MXCSR). `for_this_thread` captures the calling thread's
    environment; `wrap(fn)` runs fn with the flags set and always restores that environment
    (captured again when called from another thread). None where unsupported: not x86-64
    Linux, no libm, or the one-time check (a subnormal product flushed, then not) failed.
    """

    MXCSR_WORD = 7  # fenv_t as 8 uint32: the MXCSR is the last one
    FTZ_DAZ = 0x8040
    _functions: tuple | None = None
    _probed = False
    _lock = threading.Lock()

    def __init__(self, get_env, set_env):
        self._get, self._set = get_env, set_env
        self._thread = threading.get_ident()
        self._saved, self._flushed = self._capture()

    @classmethod
    def for_this_thread(cls) -> DenormalFlush | None:
        functions = cls._load()
        return None if functions is None else cls(*functions)

    def _capture(self):
        saved = (ctypes.c_uint32 * 8)()
        if self._get(saved) != 0:
            raise OSError("fegetenv failed")
        flushed = (ctypes.c_uint32 * 8)(*saved)
        flushed[self.MXCSR_WORD] |= self.FTZ_DAZ
        return saved, flushed

    def wrap(self, fn):
        set_env, ident = self._set, threading.get_ident

        def flushed_call():
            if ident() == self._thread:
                saved, flushed = self._saved, self._flushed
            else:  # pragma: no cover - steppers are made and used by one decode, in one thread
                saved, flushed = self._capture()
            set_env(flushed)
            try:
                return fn()
            finally:
                set_env(saved)

        return flushed_call

    @classmethod
    def _load(cls):
        with cls._lock:
            if not cls._probed:
                cls._probed = True
                cls._functions = cls._probe()
        return cls._functions

    @classmethod
    def _probe(cls):
        if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
            return None
        try:
            libm = ctypes.PyDLL("libm.so.6")
            get_env, set_env = libm.fegetenv, libm.fesetenv
        except (OSError, AttributeError):
            return None
        try:
            probe = cls(get_env, set_env)
        except OSError:
            return None
        tiny = np.array([1e-39], dtype=np.float32)  # a subnormal float32
        one = np.float32(1.0)
        flushed = probe.wrap(lambda: float((tiny * one)[0]))()
        restored = float((tiny * one)[0])
        return (get_env, set_env) if flushed == 0.0 and restored != 0.0 else None
