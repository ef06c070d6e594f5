"""The neural field controller (paper eq. 6) as Taichi kernels, for a batch of worms.

State ``X[g, q, b, i, j]``: group g (0 circumferential, 1 longitudinal), population q
(0 E, 1 Ia, 2 Ip), worm b, axial cell i (0 = head), circumferential cell j. Dimensionless
activities; time in tau_e. One step:

1. soft boundary: E *= ramp (the paper's soft zero padding, at the start of every step);
2. pad every population along the body by the boundary mode (zero, mirror, circular), so
   the convolution loops need no bounds tests;
3. separable convolutions: axial then around the body (periodic). ``K_e * E`` serves the
   E, Ia and Ip equations; one ``K_c`` convolution of Ia (and of Ip) over the body extended
   by the offset gives ``K_a * Ia`` (read ``offset`` rows toward the tail),
   ``K_c * Ia`` (unshifted) and the other group's cross-inhibition: 3 convolutions per
   group instead of 6;
4. the update (forward Euler or Heun): the sigmoids' arguments cell by cell, then the
   sigmoids and the step in chunks of UPDATE_LANES cells (``_update_chunk``);
5. optional noise on E, from a counter-based hash (reproducible under any threading).

Two schedules of the same per-cell functions:
- ``fused``: one kernel launch for any number of steps, parallel over the worms of the
  batch (one worm per CPU task: ``wormfield/device.py``), each worm's grid serial. On the CPU
  worms whose step takes up to FUSED_MAX_MACS multiply-adds, or any batch of two or
  more.
- ``wide``: one launch per stage per step, each stage's rows or convolution chunks shared
  out over the CPU's threads (``device.Runs``), on a GPU a thread each: one worm on a
  large grid on the CPU, and every field on a GPU, where a thread per worm would leave
  most of the device idle (the body likewise: ``mechanics/body_wide.py``). Each of its
  ten parallel loops a step costs the CPU backend a dispatch to its threads, so on a
  2-core CPU it catches up with the fused schedule only at tens of millions of
  multiply-adds a step (``python studies/field/bench_schedules.py`` measures where).

The convolutions read and write flat 1-D copies, LANES consecutive outputs at a time
(``_conv_chunk``), code that LLVM turns into SIMD instructions; the comments there and at
``_bounded`` say what keeps it from doing so.
"""


import math

import numpy as np
import taichi as ti

from . import fastexp
from . import kernels as K
from wormfield import device
from wormfield.device import FieldGroup
from .params import GROUPS, POPULATIONS, FieldParams

FUSED_MAX_MACS = 40_000_000  # "auto" on the CPU: fused when one worm's step is at most this many multiply-adds...
FUSED_MIN_BATCH = 2  # ...or the batch alone can keep the cores busy (off the CPU: wide)
# outputs of one convolution chunk. 8 ran the default field 14 % faster in f32 (10,675
# against 9,134 steps/s) but took 7.8 s to compile it instead of 3.0 (the unrolled code is
# lanes x taps long), which made the test suite's first run several times longer
LANES = 4
# cells of one update chunk (_update_chunk). 16 ran 150 x 32 at 2,866 / 2,841 steps/s
# against 4,018 / 4,006 with 8, and 512 x 64 at 311 / 381 against 417 / 410; 1-D and the
# 210 x 8 alike (``python studies/field/bench_schedules.py --grids 150x1 210x8 150x32
# 512x64 --update-lanes 16``, fused column; two runs each)
UPDATE_LANES = 8
UNROLL_MAX_TAPS = 64  # widest one-sided kernel whose taps are unrolled




@ti.data_oriented
class NeuralField:
    """E, Ia, Ip of both actuator groups on a (batch, n_axial, n_circ) grid."""

    def __init__(self, params: FieldParams, batch: int = 1, schedule: str = "auto"):
        if not isinstance(batch, int) or batch < 1:
            raise ValueError(f"batch = {batch!r}: must be an integer >= 1")
        if schedule not in ("auto", "fused", "wide"):
            raise ValueError(f"schedule = {schedule!r}: must be 'auto', 'fused' or 'wide'")
        self.params = p = params
        self.batch = B = batch
        N, M = p.n_axial, p.n_circ
        if schedule == "auto":
            fused = device.on_cpu() and (K.convolution_macs(p) <= FUSED_MAX_MACS or B >= FUSED_MIN_BATCH)
            schedule = "fused" if fused else "wide"
        self.schedule = schedule
        # convolution taps as a static unroll with the weights compiled in (what lets LLVM
        # vectorise the chunks, _conv_chunk); the loop form stays for kernels wider than
        # this many taps, whose unrolled code would compile slowly
        self.unrolled = max(p.radius_e, p.radius_i) <= UNROLL_MAX_TAPS
        self.N, self.M, self.B = N, M, B
        self.Re, self.Ri, self.d, self.H = p.radius_e, p.radius_i, p.offset, p.halo
        self.NE = N + 2 * self.d  # rows of the extended inhibitory convolutions
        self.NP = N + 2 * self.H  # rows of the padded copies
        # the update's runs of cells (_update_chunk): the body in 1-D, each row in 2-D, in
        # chunks of UL cells, a power of two (the lanes fill SIMD registers) no longer
        # than a run, the last chunk of a run shorter
        self.NK = N if M == 1 else M  # cells of a run
        self.NR = 1 if M == 1 else N  # runs
        self.UL = min(UPDATE_LANES, 1 << (self.NK.bit_length() - 1))
        self.NC = (self.NK + self.UL - 1) // self.UL  # chunks of a run
        self.heun = p.integrator == "heun"
        self.noisy = p.noise_std > 0
        self.soft = p.boundary == "soft" and p.n_ramp > 0
        self.dtype = device.np_float()
        self.stride = device.stride()  # iterations per worm of the fused parallel loop
        self.spread = device.Runs()  # the wide one's stages: a run of items per thread

        kce, kci = K.circ_kernel(p.sigma_e_circ, M, p.truncate), K.circ_kernel(p.sigma_i_circ, M, p.truncate)
        self.Rce, self.Rci = len(kce) // 2, len(kci) // 2
        shape = (2, 3, B, N, M)
        self._mem = mem = FieldGroup()  # all fields in one SNode tree (wormfield/device.py)
        self.X = mem.field(float, shape)
        self.X0 = mem.field(float, shape if self.heun else (1, 1, 1, 1, 1))
        self.D1 = mem.field(float, shape if self.heun else (1, 1, 1, 1, 1))
        # The convolutions work on flat 1-D fields, LANES consecutive outputs at a time
        # (see _conv_chunk), in blocks: one block per (group, population, worm), its rows
        # of M cells one after another. Each output block's length is rounded up to whole
        # chunks, so that a chunk's spare lanes never write into the next block (another
        # worm's, perhaps, on another thread); reads past a block's end land in the next
        # block or in the few cells of slack at the end, and only feed the spare lanes.
        self.SP = self.NP * M  # padded copies of all three populations: block (g*3+q)*B+b
        self.P = mem.field(float, 6 * B * self.SP + LANES)
        self.SOE, self.SOI = _whole_chunks(N * M), _whole_chunks(self.NE * M)
        self.TE = mem.field(float, 2 * B * self.SOE)  # K_e along the body of E: block g*B+b
        self.TI = mem.field(float, 4 * B * self.SOI)  # K_c along the body of Ia, Ip: (g*2+q)*B+b
        # Around the body (2-D): the axial results are copied column by column (a block
        # of L = M + 2 HC columns of its rows, the HC columns on either side wrapped
        # around the body), so that the neighbours around the body lie a whole column
        # apart, like the axial ones a whole row apart; the results CE, CI are stored
        # column by column too. (Neighbours one cell apart defeat the vectoriser: LLVM
        # merges the loads that the lanes share, 0.9 against 13 GMAC/s in a throwaway
        # timing of a 7-tap convolution.)
        self.HC = max(self.Rce, self.Rci) if M > 1 else 0
        self.L = M + 2 * self.HC
        two_d = M > 1
        # a column's cells lie CSE (E) or CSI (Ia, Ip) apart: its rows, and 16 more when
        # the rows are a multiple of 32, which would put a convolution's taps, whole
        # columns apart, into a few of the L1 cache's sets
        self.CSE, self.CSI = _column_stride(N), _column_stride(self.NE)
        self.SHE, self.SHI = self.L * self.CSE, self.L * self.CSI
        self.SCE, self.SCI = _whole_chunks(M * self.CSE), _whole_chunks(M * self.CSI)
        self.HE = mem.field(float, 2 * B * self.SHE + LANES if two_d else 1)
        self.HI = mem.field(float, 4 * B * self.SHI + LANES if two_d else 1)
        self.CE = mem.field(float, 2 * B * self.SCE if two_d else 1)
        self.CI = mem.field(float, 4 * B * self.SCI if two_d else 1)
        self.U = mem.field(float, (2, 2, B, N, M))
        self.DR = mem.field(float, 6 * B * N * M)  # the sigmoids' arguments, block (g*3+q)*B+b
        self.wa = mem.field(float, (2, B, M))  # descending weights per group, worm, column
        self.wp = mem.field(float, (2, B, M))
        self.seeds = mem.field(ti.u32, B)  # noise seed per worm
        ke, kc = K.gaussian(p.sigma_e, self.Re), K.gaussian(p.sigma_i, self.Ri)
        self.ke, self.kc, self.kce, self.kci = (self._const(k) for k in (ke, kc, kce, kci))
        self.ramp = self._const(K.ramp(p))
        self.src = mem.field(ti.i32, self.NP,
                             fill=K.source_index(np.arange(-self.H, N + self.H), N, p.boundary).astype(np.int32))
        # the four convolutions: the folded taps k[0], k[1], ... (centre first) as Python
        # floats, compiled into the unrolled loops; the same weights as a field (loop
        # form); the distance between neighbours in the flat layout (a row along the body,
        # a column around it)
        self._taps = tuple([float(v) for v in k[len(k) // 2:]] for k in (ke, kc, kce, kci))
        self._kfield = (self.ke, self.kc, self.kce, self.kci)
        self._step = (M, M, self.CSE, self.CSI)
        self.noise_scale = p.noise_std * math.sqrt(p.dt)
        mem.finalize()
        self._set_weights = device.Writer(self.wa, self.wp)  # one kernel for both
        self.set_descending(1.0, 1.0)
        self.reset()
        device.remember(self)

    def renew(self) -> None:
        """Back to what the constructor left, its kernels still compiled (how a closed
        ``Simulation`` hands its field on): every field as allocated and filled, the
        attributes as set, the descending signals 1, the initial pattern."""
        device.restore(self)
        self._mem.renew()
        self.set_descending(1.0, 1.0)
        self.reset()

    def _const(self, a: np.ndarray):
        return self._mem.field(float, len(a), fill=a.astype(self.dtype))

    # --- public interface --------------------------------------------------------------
    def reset(self, seed=0) -> None:
        """Back to the initial pattern, in place; sensor inputs cleared; step count 0.
        ``seed``: the noise seed of every worm, or one per worm (a worm's noise depends on
        its own seed only, so worm b of a batch matches a single run with its seed)."""
        p = self.params
        x = np.zeros((2, 3, self.B, self.N, self.M), self.dtype)
        s = K.initial_pattern(p)[None, :, None]
        x[0, 0], x[1, 0] = s, p.initial_amplitude - s
        self.X.from_numpy(x)
        self.U.fill(0.0)
        self.seeds.from_numpy(K.worm_seeds(seed, self.B).astype(np.uint32))
        self.n_steps = 0

    def set_descending(self, w_iae, w_ipe) -> None:
        """Descending signals: floats, arrays of shape (batch, n_circ) for both actuator
        groups, or (2, batch, n_circ), the circumferential group first."""
        both = []
        for name, v in (("w_iae", w_iae), ("w_ipe", w_ipe)):
            a = np.asarray(v, dtype=np.float64)
            try:
                a = np.broadcast_to(a, (2, self.B, self.M))
            except ValueError:
                raise ValueError(f"{name} has shape {a.shape}: must be a scalar, (batch, n_circ) = "
                                 f"({self.B}, {self.M}) or (2, batch, n_circ)") from None
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{name} holds non-finite values")
            both.append(a)
        self._set_weights(*both)

    def inject(self, group: str, pop: str, values) -> None:
        """Sensor input added inside the sigmoid of ``pop`` ("Ia" or "Ip") of ``group``,
        held until the next call; shape (batch, n_axial, n_circ) or broadcastable."""
        g = _index(GROUPS, group, "group")
        q = _index(("Ia", "Ip"), pop, "population (sensor input goes to Ia or Ip)")
        a = np.broadcast_to(np.asarray(values, np.float64), (self.B, self.N, self.M))
        self._set_input(g, q, np.ascontiguousarray(a, self.dtype))

    def inject_inhibitory(self, ia, ip) -> None:
        """``inject`` of ``ia`` into Ia and ``ip`` into Ip of both groups, in one launch
        (the sensors' path, every control step with feedback on)."""
        shape = (self.B, self.N, self.M)
        a, p = (np.ascontiguousarray(np.broadcast_to(np.asarray(v, np.float64), shape), self.dtype)
                for v in (ia, ip))
        self._set_inhibitory_inputs(a, p)

    def read(self, group: str, pop: str) -> np.ndarray:
        """A population as an array of shape (batch, n_axial, n_circ); row 0 = head."""
        g, q = _index(GROUPS, group, "group"), _index(POPULATIONS, pop, "population")
        out = np.empty((self.B, self.N, self.M), self.dtype)
        self._get_pop(g, q, out)
        return out

    def read_all(self) -> np.ndarray:
        """The whole state, shape (2, 3, batch, n_axial, n_circ)."""
        return device.read(self.X)  # one serial copy on the CPU: a record's read

    def step(self, n: int = 1) -> None:
        """Advance ``n`` field steps of ``params.dt`` each."""
        n = int(n)
        if n <= 0:
            return
        if self.schedule == "fused" and device.many_steps_per_launch():
            self._advance_fused(n, self.n_steps)
        elif self.schedule == "fused":
            for s in range(n):
                self._advance_fused(1, self.n_steps + s)
        else:
            for s in range(n):
                self._wide_step(self.n_steps + s)
        self.count_steps(n)

    def count_steps(self, n: int) -> None:
        """Count ``n`` steps that another kernel ran through ``advance_worm`` (the
        coupling's launch, wormfield/coupling.py), or take back ``-n`` that it dropped: the
        step index the noise is drawn at, as ``step`` keeps it."""
        self.n_steps += int(n)

    @property
    def state_bytes(self) -> int:
        """Bytes of Taichi memory this field holds."""
        size = np.dtype(self.dtype).itemsize
        fields = [self.X, self.X0, self.D1, self.DR, self.P, self.TE, self.TI, self.HE, self.HI, self.CE, self.CI,
                  self.U, self.wa, self.wp]
        return size * sum(int(np.prod(f.shape)) for f in fields)

    # --- per-cell stages (shared by both schedules) ---------------------------------------
    @ti.func
    def excitatory(self, g, b, i, j):
        """E of group g (0 circumferential, 1 longitudinal), worm b, cell (i, j), read
        inside a kernel (the coupling's readout, wormfield/coupling.py; on the host:
        ``read``)."""
        return self.state(g, 0, b, i, j)

    @ti.func
    def state(self, g, q, b, i, j):
        """Population q (0 E, 1 Ia, 2 Ip) of group g, worm b, cell (i, j), read inside a
        kernel (the coupling keeps the state at the body's time while the field runs
        ahead, wormfield/coupling.py; on the host: ``read_all``)."""
        return self.X[g, q, b, i, j]

    @ti.func
    def set_state(self, g, q, b, i, j, value):
        """Write what ``state`` reads (the coupling's restore of the state it kept)."""
        self.X[g, q, b, i, j] = value

    @ti.func
    def S(self, x):
        return (self.params.sig_gain / (1.0 + self.params.sig_a * fastexp.exp(-self.params.sig_slope * x))
                - self.params.sig_shift)

    @ti.func
    def _ramp_cell(self, g, b, i, j):
        self.X[g, 0, b, i, j] = self.X[g, 0, b, i, j] * self.ramp[i]

    @ti.func
    def _save_cell(self, g, q, b, i, j):
        self.X0[g, q, b, i, j] = self.X[g, q, b, i, j]

    @ti.func
    def _pad_cell(self, g, q, b, r, j):
        s = self.src[r]
        v = 0.0
        if s >= 0:
            v = self.X[g, q, b, s, j]
        self.P[((g * 3 + q) * self.B + b) * self.SP + r * self.M + j] = v

    # One chunk of any of the four convolutions: LANES consecutive outputs of a flat
    # block, accumulated in a small vector that LLVM turns into SIMD instructions (a
    # scalar loop over 5-D indices was not vectorised: 2.1 against 16 GMAC/s in a
    # throwaway timing of a 31-tap axial convolution). The kernels are symmetric: fold
    # the taps, k[0] x[c] + sum_m k[m] (x[c-m] + x[c+m]), half the multiplies.
    # Two forms: a static unroll with the weights compiled in (the default,
    # ``self.unrolled``), and a loop over a weight field: for very wide kernels, and for
    # neighbours one cell apart (the 1-D field's axial convolution), where the unrolled
    # lanes share most of their loads and LLVM's merging of them defeats the vectoriser
    # (1-D field: 82,000 steps/s unrolled, 96,000 looped).
    @ti.func
    def _conv_chunk(self, kind: ti.template(), src: ti.template(), s, dst: ti.template(), o):
        """dst[o + l] = sum_m k[m] src[s + l + m * step], m = -R .. R, for l < LANES."""
        taps = ti.static(self._taps[kind])
        step = ti.static(self._step[kind])
        acc = ti.Vector([0.0] * LANES)
        for l in ti.static(range(LANES)):
            acc[l] = taps[0] * src[s + l]
        if ti.static(self.unrolled and step > 1):
            for m in ti.static(range(1, len(taps))):
                for l in ti.static(range(LANES)):
                    acc[l] += taps[m] * (src[s + l - m * step] + src[s + l + m * step])
        else:
            R = ti.static(len(taps) - 1)
            for m in range(1, R + 1):
                k = self._kfield[kind][R + m]
                for l in ti.static(range(LANES)):
                    acc[l] += k * (src[s + l - m * step] + src[s + l + m * step])
        for l in ti.static(range(LANES)):
            dst[o + l] = acc[l]

    @ti.func
    def _axial_e_chunk(self, g, b, c):
        """Chunk c of K_e * E along the body; padded row H + i is body row i."""
        o = c * LANES
        self._conv_chunk(0, self.P, (g * 3 * self.B + b) * self.SP + self.H * self.M + o,
                         self.TE, (g * self.B + b) * self.SOE + o)

    @ti.func
    def _axial_i_chunk(self, g, q, b, c):
        """Chunk c of K_c * Ia (q 0) or Ip (q 1) over the extended rows (e = i + d)."""
        o = c * LANES
        self._conv_chunk(1, self.P, ((g * 3 + 1 + q) * self.B + b) * self.SP + (self.H - self.d) * self.M + o,
                         self.TI, ((g * 2 + q) * self.B + b) * self.SOI + o)

    @ti.func
    def _halo_row(self, src: ti.template(), s, dst: ti.template(), h0, stride: ti.template()):
        """Row of M cells at src[s:] into column order: dst[h0 + c * stride] for the L
        haloed columns c, the HC on either side wrapped around the body."""
        # in three runs, without a modulo per cell (an integer division costs about as
        # much as the convolution around the body); HC < M / 2 (kernels.circ_kernel)
        for c in range(self.HC):
            dst[h0 + c * stride] = src[s + c - self.HC + self.M]
        for c in range(self.HC, self.HC + self.M):
            dst[h0 + c * stride] = src[s + c - self.HC]
        for c in range(self.HC + self.M, self.L):
            dst[h0 + c * stride] = src[s + c - self.HC - self.M]

    @ti.func
    def _halo_e_row(self, g, b, i):
        k = g * self.B + b
        self._halo_row(self.TE, k * self.SOE + i * self.M, self.HE, k * self.SHE + i, self.CSE)

    @ti.func
    def _halo_i_row(self, g, q, b, e):
        k = (g * 2 + q) * self.B + b
        self._halo_row(self.TI, k * self.SOI + e * self.M, self.HI, k * self.SHI + e, self.CSI)

    @ti.func
    def _circ_e_chunk(self, g, b, c):
        k, o = g * self.B + b, c * LANES
        self._conv_chunk(2, self.HE, k * self.SHE + self.HC * self.CSE + o, self.CE, k * self.SCE + o)

    @ti.func
    def _circ_i_chunk(self, g, q, b, c):
        k, o = (g * 2 + q) * self.B + b, c * LANES
        self._conv_chunk(3, self.HI, k * self.SHI + self.HC * self.CSI + o, self.CI, k * self.SCI + o)

    @ti.func
    def _ce(self, g, b, i, j):
        """(K_e * E) of group g at body cell (i, j)."""
        v = 0.0
        if ti.static(self.M > 1):
            v = self.CE[(g * self.B + b) * self.SCE + j * self.CSE + i]
        else:
            v = self.TE[(g * self.B + b) * self.SOE + i]
        return v

    @ti.func
    def _ci(self, g, q, b, e, j):
        """(K_c * Ia) (q 0) or (K_c * Ip) (q 1) of group g at extended row e, cell j."""
        k = (g * 2 + q) * self.B + b
        v = 0.0
        if ti.static(self.M > 1):
            v = self.CI[k * self.SCI + j * self.CSI + e]
        else:
            v = self.TI[k * self.SOI + e]
        return v

    @ti.func
    def _drive(self, g, q: ti.template(), b, i, j):
        """The sigmoid's argument of population q of group g at one cell."""
        d = self.d
        ce = self._ce(g, b, i, j)
        drive = 0.0
        if ti.static(q == 0):
            h = 1 - g
            cross = 0.5 * (self._ci(h, 0, b, i + d, j) + self._ci(h, 1, b, i + d, j))
            drive = (self.params.w_ee * ce - self.wa[g, b, j] * self._ci(g, 0, b, i + 2 * d, j)
                     - self.wp[g, b, j] * self._ci(g, 1, b, i, j) - self.params.w_ice * cross)
        else:
            drive = self.params.w_ei * ce - self.params.w_ii * self._ci(g, q - 1, b, i + d, j) + self.U[g, q - 1, b, i, j]
        return drive

    @ti.func
    def _drives_cell(self, g, b, i, j):
        """The three sigmoids' arguments of group g at one cell, into DR."""
        for q in ti.static(range(3)):
            self.DR[self._dr(g, q, b) + i * self.M + j] = self._drive(g, q, b, i, j)

    @ti.func
    def _dr(self, g, q, b):
        """Start of the block of DR that holds population q of group g of worm b."""
        return ((g * 3 + q) * self.B + b) * self.N * self.M

    @ti.func
    def _advance_cell(self, stage, g, q, b, i, j, s):
        """d/dt X = (-X + s) / tau with s = S(drive). Euler: X += dt f(X). Heun stage 0:
        D1 = f(X0), X = X0 + dt D1; stage 1: X = X0 + dt/2 (D1 + f(X))."""
        dt = self.params.dt
        tau = self.params.tau_e if q == 0 else self.params.tau_i
        f = (-self.X[g, q, b, i, j] + s) / tau
        if ti.static(not self.heun):
            self.X[g, q, b, i, j] = self.X[g, q, b, i, j] + dt * f
        else:
            if stage == 0:
                self.D1[g, q, b, i, j] = f
                self.X[g, q, b, i, j] = self.X0[g, q, b, i, j] + dt * f
            else:
                self.X[g, q, b, i, j] = self.X0[g, q, b, i, j] + 0.5 * dt * (self.D1[g, q, b, i, j] + f)

    @ti.func
    def _cell(self, r, k):
        """Body cell (i, j) of cell k of update run r: a run is the body in 1-D, a row in 2-D."""
        i, j = r, k
        if ti.static(self.M == 1):
            i, j = k, 0
        return i, j

    @ti.func
    def _update_chunk(self, stage, g, q, b, r, c):
        """The update of population q of group g at cells c * UL .. + UL of run r (fewer
        in a run's last chunk), from the arguments in DR. A whole chunk's sigmoids are
        computed lane by lane in a small vector, which LLVM turns into SIMD instructions
        (fastexp.py)."""
        k0, base = c * self.UL, self._dr(g, q, b) + r * self.NK
        if k0 + self.UL <= self.NK:
            s = ti.Vector([0.0] * self.UL)
            for l in ti.static(range(self.UL)):
                s[l] = self.S(self.DR[base + k0 + l])
            for l in ti.static(range(self.UL)):
                i, j = self._cell(r, k0 + l)
                self._advance_cell(stage, g, q, b, i, j, s[l])
        else:
            for k in range(k0, self.NK):
                i, j = self._cell(r, k)
                self._advance_cell(stage, g, q, b, i, j, self.S(self.DR[base + k]))

    @ti.func
    def _noise_cell(self, step, g, b, i, j):
        cell = ti.cast((g * self.N + i) * self.M + j, ti.u32)  # the cell within its worm
        base = _hash32((self.seeds[b] * ti.u32(0x9E3779B9) + ti.u32(step) * ti.u32(0x85EBCA6B)) ^ cell)
        u1 = (ti.cast(_hash32(base ^ ti.u32(0x68E31DA4)), ti.f64) + 1.0) / 4294967296.0
        u2 = ti.cast(_hash32(base ^ ti.u32(0x1B56C4E9)), ti.f64) / 4294967296.0
        xi = ti.sqrt(-2.0 * ti.log(u1)) * ti.cos(2.0 * math.pi * u2)
        self.X[g, 0, b, i, j] = self.X[g, 0, b, i, j] + ti.cast(self.noise_scale * xi, float)

    # --- fused schedule: one launch, parallel over worms --------------------------------
    # Nested range loops, not ti.ndrange: an ndrange is flattened and each iteration pays
    # an integer div/mod per axis, more than the work of a cheap stage.
    @ti.func
    def _convolve_worm(self, b):
        self.pad_worm(b)
        self.along_worm(b)
        if ti.static(self.M > 1):
            self.halo_worm(b)
            self.around_worm(b)

    # the stages of _convolve_worm (studies/field/bench_field_stages.py times them one by one)
    @ti.func
    def pad_worm(self, b):
        # the halo rows through the boundary's source index; the body's rows as a plain
        # copy, which LLVM can vectorise (the source index's gather and test cannot be)
        for g, q in ti.ndrange(2, 3):
            for r in range(self.H):
                for j in range(self.M):
                    self._pad_cell(g, q, b, r, j)
            base = ((g * 3 + q) * self.B + b) * self.SP + self.H * self.M
            for i in range(self.N):
                for j in range(self.M):
                    self.P[base + i * self.M + j] = self.X[g, q, b, i, j]
            for r in range(self.H + self.N, self.NP):
                for j in range(self.M):
                    self._pad_cell(g, q, b, r, j)

    @ti.func
    def along_worm(self, b):
        for g in range(2):
            for c in range(self.SOE // LANES):
                self._axial_e_chunk(g, b, c)
            for q in range(2):
                for c in range(self.SOI // LANES):
                    self._axial_i_chunk(g, q, b, c)

    @ti.func
    def halo_worm(self, b):
        for g in range(2):
            for i in range(self.N):
                self._halo_e_row(g, b, i)
            for q in range(2):
                for e in range(self.NE):
                    self._halo_i_row(g, q, b, e)

    @ti.func
    def around_worm(self, b):
        for g in range(2):
            for c in range(self.SCE // LANES):
                self._circ_e_chunk(g, b, c)
            for q in range(2):
                for c in range(self.SCI // LANES):
                    self._circ_i_chunk(g, q, b, c)

    @ti.func
    def begin_worm(self, b):
        """The start of a step: the soft boundary's ramp, and Heun's copy of the state."""
        for g in range(2):
            for i in range(self.N):
                for j in range(self.M):
                    if ti.static(self.soft):
                        self._ramp_cell(g, b, i, j)
                    if ti.static(self.heun):
                        for q in range(3):
                            self._save_cell(g, q, b, i, j)

    @ti.func
    def update_worm(self, b, stage):
        """The update of ``stage`` (Heun's 0 or 1) of every cell: the sigmoids' arguments
        cell by cell, then the sigmoids and the step chunk by chunk."""
        self.drives_worm(b)
        self.chunks_worm(b, stage)

    # the update's two passes (studies/field/bench_field_stages.py times them apart; the
    # ti.funcs named ``*_worm`` without a leading underscore are one worm's stages of a
    # fused step, public for that timing)
    @ti.func
    def drives_worm(self, b):
        for g in range(2):
            for i in range(self.N):
                for j in range(self.M):
                    self._drives_cell(g, b, i, j)

    @ti.func
    def chunks_worm(self, b, stage):
        for g, q in ti.ndrange(2, 3):
            for r in range(self.NR):
                for c in range(self.NC):
                    self._update_chunk(stage, g, q, b, r, c)

    @ti.kernel
    def _advance_fused(self, n: ti.i32, step0: ti.i32):
        self._fused_steps(n, step0)

    @ti.func
    def _fused_steps(self, n, step0):
        """``n`` steps of every worm (a parallel loop: also run inside the coupled control
        step's kernel, wormfield/coupling.py)."""
        # the only parallel loop: worms are independent, one worm per CPU task (wormfield/device.py).
        # The worm index comes from a serial loop over the batch, not from t // stride: an
        # index whose range LLVM knows lets it vectorise the convolution chunks (with
        # t // stride, clamped or not, a batch of 2 or more ran at a quarter of the speed
        # of one worm per core: 2,840 against 11,150 worm-steps/s, 150 x 8, one thread)
        for t in range(self.B * self.stride):
            if t % self.stride == 0:
                for b in range(self.B):
                    if b == t // self.stride:
                        self.advance_worm(b, n, step0)

    @ti.func
    def advance_worm(self, b, n, step0):
        """``n`` steps of worm ``b`` alone, inside a kernel (serial: one thread runs them),
        the fused schedule's; ``step0`` is the field's step count at the first (it seeds
        the noise). The state ``X`` (2 groups, 3 populations, batch, n_axial, n_circ) is
        read and written in place; the coupling reads worm b's E from it."""
        for s in range(n):
            self.begin_worm(b)
            # Heun's two stages in a loop rather than written out: the convolutions are
            # inlined once (their unrolled chunks take most of the compile time)
            for stage in range(2 if ti.static(self.heun) else 1):
                self._convolve_worm(b)
                self.update_worm(b, stage)
            if ti.static(self.noisy):
                for g in range(2):
                    for i in range(self.N):
                        for j in range(self.M):
                            self._noise_cell(step0 + s, g, b, i, j)

    # --- wide schedule: one launch per stage, parallel over rows or chunks of all worms --
    # Each stage's items (rows of cells, serial along the row, or convolution chunks) are
    # shared out in equal runs, one run per CPU thread (wormfield/device.py); an item's
    # (block, worm, row) comes from its flat index.
    @ti.func
    def _split(self, k, rows):
        """(group or group*n+population, worm, row) of item k of a per-row stage."""
        return k // (self.B * rows), (k // rows) % self.B, k % rows

    @ti.kernel
    def _k_begin(self):
        for t in range(ti.static(self.spread.iterations(2 * self.B * self.N))):
            lo, hi = self.spread.run(t, 2 * self.B * self.N)
            for k in range(lo, hi):
                g, b, i = self._split(k, self.N)
                for j in range(self.M):
                    if ti.static(self.soft):
                        self._ramp_cell(g, b, i, j)
                    if ti.static(self.heun):
                        for q in ti.static(range(3)):
                            self._save_cell(g, q, b, i, j)

    @ti.kernel
    def _k_pad(self):
        for t in range(ti.static(self.spread.iterations(6 * self.B * self.NP))):
            lo, hi = self.spread.run(t, 6 * self.B * self.NP)
            for k in range(lo, hi):
                gq, b, r = self._split(k, self.NP)
                for j in range(self.M):
                    self._pad_cell(gq // 3, gq % 3, b, r, j)

    @ti.kernel
    def _k_chunks(self, around: ti.template()):
        """The convolution chunks along the body (``around`` False) or around it (True)."""
        e_chunk = ti.static(self._circ_e_chunk if around else self._axial_e_chunk)
        i_chunk = ti.static(self._circ_i_chunk if around else self._axial_i_chunk)
        ne = ti.static((self.SCE if around else self.SOE) // LANES)  # chunks per block
        ni = ti.static((self.SCI if around else self.SOI) // LANES)
        for t in range(ti.static(self.spread.iterations(2 * self.B * ne))):
            lo, hi = self.spread.run(t, 2 * self.B * ne)
            for k0 in range(lo, hi):
                k = _bounded(k0, 2 * self.B * ne)
                e_chunk(k // (self.B * ne), (k // ne) % self.B, k % ne)
        for t in range(ti.static(self.spread.iterations(4 * self.B * ni))):
            lo, hi = self.spread.run(t, 4 * self.B * ni)
            for k0 in range(lo, hi):
                k = _bounded(k0, 4 * self.B * ni)
                gq = k // (self.B * ni)
                i_chunk(gq // 2, gq % 2, (k // ni) % self.B, k % ni)

    @ti.kernel
    def _k_halo(self):
        for t in range(ti.static(self.spread.iterations(2 * self.B * self.N))):
            lo, hi = self.spread.run(t, 2 * self.B * self.N)
            for k in range(lo, hi):
                g, b, i = self._split(k, self.N)
                self._halo_e_row(g, b, i)
        for t in range(ti.static(self.spread.iterations(4 * self.B * self.NE))):
            lo, hi = self.spread.run(t, 4 * self.B * self.NE)
            for k in range(lo, hi):
                gq, b, e = self._split(k, self.NE)
                self._halo_i_row(gq // 2, gq % 2, b, e)

    @ti.kernel
    def _k_update(self, stage: ti.i32):
        for t in range(ti.static(self.spread.iterations(2 * self.B * self.N))):
            lo, hi = self.spread.run(t, 2 * self.B * self.N)
            for k in range(lo, hi):
                g, b, i = self._split(k, self.N)
                for j in range(self.M):
                    self._drives_cell(g, b, i, j)
        items = ti.static(6 * self.B * self.NR * self.NC)  # chunks of every run
        for t in range(ti.static(self.spread.iterations(items))):
            lo, hi = self.spread.run(t, items)
            for k in range(lo, hi):
                gq, b, rc = self._split(k, self.NR * self.NC)
                self._update_chunk(stage, gq // 3, gq % 3, b, rc // self.NC, rc % self.NC)

    @ti.kernel
    def _k_noise(self, step: ti.i32):
        for t in range(ti.static(self.spread.iterations(2 * self.B * self.N))):
            lo, hi = self.spread.run(t, 2 * self.B * self.N)
            for k in range(lo, hi):
                g, b, i = self._split(k, self.N)
                for j in range(self.M):
                    self._noise_cell(step, g, b, i, j)

    def _wide_convolve(self):
        self._k_pad()
        self._k_chunks(False)
        if self.M > 1:
            self._k_halo()
            self._k_chunks(True)

    def _wide_step(self, step: int):
        self._k_begin()
        self._wide_convolve()
        self._k_update(0)
        if self.heun:
            self._wide_convolve()
            self._k_update(1)
        if self.noisy:
            self._k_noise(step)

    # --- host <-> device -----------------------------------------------------------------
    @ti.kernel
    def _set_input(self, g: ti.i32, q: ti.i32, v: ti.types.ndarray(ndim=3)):
        for b, i, j in ti.ndrange(self.B, self.N, self.M):
            self.U[g, q, b, i, j] = v[b, i, j]

    @ti.kernel
    def _set_inhibitory_inputs(self, ia: ti.types.ndarray(ndim=3), ip: ti.types.ndarray(ndim=3)):
        ti.loop_config(serialize=ti.static(device.serial_copies()))  # a small copy (wormfield/device.py)
        for b, i, j in ti.ndrange(self.B, self.N, self.M):
            for g in ti.static(range(2)):
                self.U[g, 0, b, i, j] = ia[b, i, j]
                self.U[g, 1, b, i, j] = ip[b, i, j]

    @ti.kernel
    def _get_pop(self, g: ti.i32, q: ti.i32, out: ti.types.ndarray(ndim=3)):
        ti.loop_config(serialize=ti.static(device.serial_copies()))
        for b, i, j in ti.ndrange(self.B, self.N, self.M):
            out[b, i, j] = self.X[g, q, b, i, j]


@ti.func
def _hash32(x):
    """lowbias32 integer hash on u32 (wrapping arithmetic), as ``kernels.hash32``."""
    x ^= x >> ti.u32(16)
    x *= ti.u32(0x7FEB352D)
    x ^= x >> ti.u32(15)
    x *= ti.u32(0x846CA68B)
    x ^= x >> ti.u32(16)
    return x


@ti.func
def _bounded(k, n: ti.template()):
    """k, which is in [0, n), clamped to it so that LLVM knows: an index of unknown range
    (from a run's bounds, or an argument) keeps the vectoriser from proving the lanes'
    addresses consecutive (no overflow), and the convolution chunks fall back to scalar
    code (1.4 against 16 GMAC/s in a throwaway timing)."""
    return ti.min(ti.max(k, 0), n - 1)


def _column_stride(rows: int) -> int:
    return rows + 16 if rows % 32 == 0 else rows


def _whole_chunks(n: int) -> int:
    """n rounded up to a whole number of convolution chunks."""
    return -(-n // LANES) * LANES


def _index(options, value, what):
    if value not in options:
        raise ValueError(f"{what} = {value!r}: must be one of {', '.join(map(repr, options))}")
    return options.index(value)
