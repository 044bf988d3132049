"""The Pinocchio plant's inner loop in C++ (fastplant.cpp), through ctypes.

plant.Plant integrates the arm with RK4 and one Pinocchio ABA call per
stage from Python; on the paper's scenario that is 16 ABA calls a sample,
and the controller, the truth's contact Jacobian and the bookkeeping add
as much again in Python. FastPlant.run does a chunk of samples of
sim.Simulation.samples in one call: per sample the measured state, the
controller (plant.ComputedTorqueController or GearedJointController on its
own model), the acceleration, the truth (contact point, force, J_c^T f)
and the RK4 substeps (Plant.step), with the same operations in the same
order on the C++ library of the same pin wheel (libpinocchio_default, the
code pin.aba and pin.rnea run), so the trajectories agree with the Python
path to rounding (tests/python/test_fastplant.py: <= 1e-9 on q, v, tau and
the truth; 1e-13 measured).

The library is compiled on first use from fastplant.cpp against the
Pinocchio headers of the installed pin wheel (site-packages/cmeel.prefix),
which takes about two minutes, and cached under $CONTACT_FASTPLANT_DIR
(default ~/.cache/contact_tools), keyed by the source, the pin version and
the flags: `python -m contact_tools.fastplant` builds it ahead of time.
"""

import ctypes
import fcntl
import hashlib
import os
import pathlib
import shlex
import subprocess
import sys

import numpy as np
import pinocchio as pin

SOURCE = pathlib.Path(__file__).with_name("fastplant.cpp")
#: The pin wheel's compile definitions (pinocchioTargets.cmake) and CMake's
#: Release flags; no -march=native, so the rounding is the wheel's.
FLAGS = [
    "-std=c++17",
    "-O3",
    "-DNDEBUG",
    "-fPIC",
    "-shared",
    "-DBOOST_MPL_LIMIT_LIST_SIZE=30",
    "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
    # The algorithms from the wheel's libpinocchio_default, the very code
    # that pin.aba runs (faster than our instantiation, and the same bits).
    "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
]


class Unavailable(RuntimeError):
    """The C++ plant cannot be built or loaded (the message says why)."""


def pin_prefix():
    """site-packages/cmeel.prefix holding the pin wheel's C++ headers."""
    import cmeel

    for p in cmeel.__path__:
        prefix = pathlib.Path(p).parent / "cmeel.prefix"
        if (prefix / "include" / "pinocchio" / "algorithm" / "aba.hpp").is_file():
            return prefix
    raise Unavailable(f"no cmeel.prefix with Pinocchio's headers next to {list(cmeel.__path__)}")


def _eigen_include(prefix):
    for cand in (prefix / "include" / "eigen3", pathlib.Path("/usr/include/eigen3")):
        if (cand / "Eigen" / "Core").is_file():
            return cand
    raise Unavailable("Eigen's headers not found (the pin prefix or /usr/include/eigen3)")


def _command(prefix, output):
    cxx = os.environ.get("CXX", "g++")
    return [
        *shlex.split(cxx),
        *FLAGS,
        "-isystem",
        str(prefix / "include"),
        "-isystem",
        str(_eigen_include(prefix)),
        str(SOURCE),
        "-o",
        str(output),
        f"-L{prefix / 'lib'}",
        "-lpinocchio_default",
        "-lboost_serialization",
        f"-Wl,-rpath,{prefix / 'lib'}",
    ]


def library_path():
    """Where the library of this source, pin version and flags is cached."""
    prefix = pin_prefix()
    key = hashlib.sha256()
    key.update(SOURCE.read_bytes())
    key.update(pin.__version__.encode())
    key.update(" ".join(_command(prefix, "out")).encode())
    cache = os.environ.get("CONTACT_FASTPLANT_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "contact_tools"
    )
    return pathlib.Path(cache) / f"libfastplant-{key.hexdigest()[:16]}.so"


def build(verbose=True):
    """Compile the library if it is not cached yet; returns its path.

    One process compiles at a time (a lock file beside it); the result is
    written to a temporary name and renamed, so a cached file is whole."""
    path = library_path()
    if path.is_file():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if path.is_file():
            return path
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        cmd = _command(pin_prefix(), tmp)
        if verbose:
            print(
                f"contact_tools.fastplant: compiling {SOURCE.name} against Pinocchio "
                f"{pin.__version__} (about two minutes, once) -> {path}",
                file=sys.stderr,
                flush=True,
            )
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True)
        except OSError as exc:
            raise Unavailable(f"cannot run the compiler {cmd[0]!r}: {exc}") from None
        if proc.returncode != 0:
            tmp.unlink(missing_ok=True)
            tail = "\n".join(proc.stderr.strip().splitlines()[-15:])
            raise Unavailable(f"compiling {SOURCE} failed ({shlex.join(cmd)}):\n{tail}")
        os.replace(tmp, path)
    return path


_LIB = None


def _library():
    global _LIB
    if _LIB is None:
        path = build()
        try:
            lib = ctypes.CDLL(str(path))
        except OSError as exc:
            raise Unavailable(f"cannot load {path}: {exc}") from None
        P, D, I = ctypes.c_void_p, ctypes.c_double, ctypes.c_int  # noqa: E741
        lib.fp_create.restype = P
        lib.fp_create.argtypes = [ctypes.c_char_p, ctypes.c_char_p, I]
        lib.fp_destroy.argtypes = [P]
        lib.fp_nv.argtypes = [P]
        lib.fp_njoints.argtypes = [P]
        lib.fp_set_friction.argtypes = [P, I, P, P, D]
        lib.fp_set_force.argtypes = [P, I, I, P, P, P, D, D, D, D]
        lib.fp_acceleration.argtypes = [P, D, P, P, P, I, P]
        lib.fp_advance.argtypes = [P, D, P, P, P, D, I]
        lib.fp_set_contact_point.argtypes = [P, I, P]
        lib.fp_truth.argtypes = [P, D, P, P, P, P]
        lib.fp_truth.restype = I
        lib.fp_sample.argtypes = [P, D, P, P, P, D, I, P, P, P, P]
        lib.fp_set_controller.argtypes = [P, ctypes.c_char_p, I, P, P, ctypes.c_char_p, I]
        lib.fp_set_controller.restype = I
        lib.fp_run.argtypes = [P, I, I, I, D, D, I, D, I] + [P] * 15
        lib.fp_run.restype = I
        for f in (
            lib.fp_set_friction,
            lib.fp_set_force,
            lib.fp_acceleration,
            lib.fp_advance,
            lib.fp_set_contact_point,
            lib.fp_sample,
        ):
            f.restype = None
        _LIB = lib
    return _LIB


def _ptr(a):
    return a.ctypes.data


class FastPlant:
    """plant.Plant's acceleration and repeated step in C++.

    Built from a Plant (its model, friction and ContactForce); the arrays
    passed in are copied, the ones returned are new."""

    def __init__(self, plant):
        lib = _library()
        self._lib = lib
        err = ctypes.create_string_buffer(512)
        handle = lib.fp_create(plant.model.saveToString().encode(), err, len(err))
        if not handle:
            raise Unavailable(f"the plant model did not load in C++: {err.value.decode()}")
        self._handle = handle
        n = plant.model.nv
        if lib.fp_nv(handle) != n or lib.fp_njoints(handle) != plant.model.njoints:
            raise Unavailable("the C++ model's size differs from the Python model's")
        self.n = n
        viscous = np.ascontiguousarray(plant.viscous, dtype=float)
        coulomb = np.ascontiguousarray(plant.coulomb, dtype=float)
        lib.fp_set_friction(
            handle,
            int(plant._has_friction),
            _ptr(viscous),
            _ptr(coulomb),
            float(plant.coulomb_smoothing),
        )
        f = plant.force
        if f is not None:
            d = np.ascontiguousarray(f.d_, dtype=float)
            S = np.ascontiguousarray(f._S_p_J, dtype=float)
            R = np.ascontiguousarray(f._R_J_L, dtype=float)
            lib.fp_set_force(
                handle,
                int(f.joint_id),
                int(f.direction == "base"),
                _ptr(d),
                _ptr(S),
                _ptr(R),
                float(f.magnitude),
                float(f.onset),
                float(f.ramp),
                float(f.end),
            )
            point = np.ascontiguousarray(f.point_L, dtype=float)
            lib.fp_set_contact_point(handle, int(f.frame_id), _ptr(point))
        self._q = np.zeros(n)
        self._v = np.zeros(n)
        self._tau = np.zeros(n)
        self._out = np.zeros(n)
        self._pq, self._pv = _ptr(self._q), _ptr(self._v)
        self._ptau, self._pout = _ptr(self._tau), _ptr(self._out)
        self._has_force = f is not None
        self._point, self._force, self._tau_ext = np.zeros(3), np.zeros(3), np.zeros(n)
        self._pp, self._pf, self._pe = _ptr(self._point), _ptr(self._force), _ptr(self._tau_ext)

    def __del__(self):
        handle = getattr(self, "_handle", None)
        if handle:
            self._lib.fp_destroy(handle)
            self._handle = None

    def acceleration(self, t, q, v, tau, with_force=True):
        """Plant.acceleration: qdd (size n), rad/s^2."""
        self._q[:] = q
        self._v[:] = v
        self._tau[:] = tau
        self._lib.fp_acceleration(
            self._handle, t, self._pq, self._pv, self._ptau, int(with_force), self._pout
        )
        return self._out.copy()

    def truth(self, t, q):
        """(point_base (3,) m, force_base (3,) N, tau_ext (n,) N m) at (t, q):
        sim.py's contact_jacobian and ContactForce.force_base; needs a force."""
        self._q[:] = q
        point, force, tau_ext = np.empty(3), np.empty(3), np.empty(self.n)
        if self._lib.fp_truth(self._handle, t, self._pq, _ptr(point), _ptr(force), _ptr(tau_ext)):
            raise ValueError("FastPlant.truth: the plant has no contact force")
        return point, force, tau_ext

    def set_controller(self, controller):
        """Run `controller` (plant.ComputedTorqueController or
        GearedJointController: its model and gains) in C++ too (for run)."""
        from contact_tools.plant import ComputedTorqueController, GearedJointController

        if isinstance(controller, GearedJointController):
            kind = 2
        elif isinstance(controller, ComputedTorqueController):
            kind = 1
        else:
            raise Unavailable(f"no C++ twin of the controller {type(controller).__name__}")
        self._kp = np.ascontiguousarray(controller.kp, dtype=float)
        self._kd = np.ascontiguousarray(controller.kd, dtype=float)
        err = ctypes.create_string_buffer(512)
        status = self._lib.fp_set_controller(
            self._handle,
            controller.model.saveToString().encode(),
            kind,
            _ptr(self._kp),
            _ptr(self._kd),
            err,
            len(err),
        )
        if status != 0:
            raise Unavailable(f"the controller model did not load in C++: {err.value.decode()}")
        self._controller = True

    def run(self, k0, k1, k_total, dt, h, substeps, quantum, feedback_true, state, desired, noise):
        """Samples k0 .. k1 - 1 of Simulation.samples with the controller in
        C++ (set_controller first). state: [q, v] (size n each), replaced by
        the state after the last sample's substeps; desired: (q_d, qd_d,
        qdd_d), each (k1 - k0, n); noise: the velocity noise (k1 - k0, n).
        Returns a dict of (k1 - k0, n) arrays q_true, v_true, q_meas, v_meas,
        tau_cmd, qdd, tau_ext and (k1 - k0, 3) point_base, force_base."""
        m, n = k1 - k0, self.n
        q = np.array(state[0], dtype=float)
        v = np.array(state[1], dtype=float)
        ins = [np.ascontiguousarray(x, dtype=float) for x in (*desired, noise)]
        for x in ins:
            if x.shape != (m, n):
                raise ValueError(f"FastPlant.run: an input of shape {x.shape}, expected {(m, n)}")
        names = ("q_true", "v_true", "q_meas", "v_meas", "tau_cmd", "qdd", "tau_ext")
        out = {name: np.empty((m, n)) for name in names}
        out["point_base"] = np.zeros((m, 3))
        out["force_base"] = np.zeros((m, 3))
        out["tau_ext"][:] = 0.0
        status = self._lib.fp_run(
            self._handle,
            k0,
            m,
            k_total,
            dt,
            h,
            substeps,
            quantum,
            int(feedback_true),
            _ptr(q),
            _ptr(v),
            *(_ptr(x) for x in ins),
            *(_ptr(out[name]) for name in names[:6]),
            _ptr(out["point_base"]),
            _ptr(out["force_base"]),
            _ptr(out["tau_ext"]),
        )
        if status != 0:
            raise RuntimeError("FastPlant.run: no controller (set_controller)")
        state[0], state[1] = q, v
        return out

    def sample(self, t, q, v, tau, h, count):
        """One sample's plant work in one call: (qdd, point_base, force_base,
        tau_ext, q_next, v_next) = acceleration(t, q, v, tau, force present),
        truth(t, q) (zeros without a force) and advance(t, q, v, tau, h, count)."""
        self._q[:] = q
        self._v[:] = v
        self._tau[:] = tau
        self._lib.fp_sample(
            self._handle,
            t,
            self._pq,
            self._pv,
            self._ptau,
            h,
            count,
            self._pout,
            self._pp,
            self._pf,
            self._pe,
        )
        return (
            self._out.copy(),
            self._point.copy(),
            self._force.copy(),
            self._tau_ext.copy(),
            self._q.copy(),
            self._v.copy(),
        )

    def advance(self, t, q, v, tau, h, count):
        """(q, v) after `count` RK4 steps of length h from t with tau held:
        Plant.step(t + i h, ...) for i = 0 .. count - 1."""
        self._q[:] = q
        self._v[:] = v
        self._tau[:] = tau
        self._lib.fp_advance(self._handle, t, self._pq, self._pv, self._ptau, h, count)
        return self._q.copy(), self._v.copy()


def main():
    """Build the library ahead of time and print its path."""
    try:
        print(build())
    except Unavailable as exc:
        print(f"contact_tools.fastplant: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
