"""Second-order irregular waves: bound sub- and super-harmonics of every component pair.

Unidirectional sea on finite depth ``d``, linear components n = 1..N of amplitude
a_n (m), intrinsic frequency σ_n (rad/s) and wavenumber k_n (rad/m) on the linear
dispersion relation σ_n² = g k_n tanh(k_n d), phase θ_n = k_n·direction·x − ω_n t + ψ_n
(ω_n = σ_n + k_n U·direction with a uniform current U).

References
----------
* M. J. Longuet-Higgins & R. W. Stewart (1962), *Radiation stress and mass
  transport in gravity waves, with application to 'surf beats'*, J. Fluid Mech.
  13, 481–504 (the bound long wave of a slowly modulated group).
* M. J. Longuet-Higgins (1963), *The effect of non-linearities on statistical
  distributions in the theory of sea waves*, J. Fluid Mech. 17, 459–480;
  M. A. Tayfun (1980), *Narrow-band nonlinear sea waves*, J. Geophys. Res. 85(C3),
  1548–1552 (the deep-water limit).
* J. N. Sharma & R. G. Dean (1981), *Second-order directional seas and associated
  wave forces*, Soc. Petrol. Eng. J. 21(1), 129–140.
* H. A. Schäffer (1996), *Second-order wavemaker theory for irregular waves*,
  Ocean Eng. 23(1), 47–88.
* J. F. Dalzell (1999), *A note on finite depth second-order wave–wave
  interactions*, Appl. Ocean Res. 21, 105–111.

Derivation (coded below from these steps, not from any other program)
---------------------------------------------------------------------
In the frame moving with the current the problem is the still-water one with σ in
place of ω (the Galilean shift turns ∂t + U∂x into ∂t and the earth-frame phases are
unchanged), so everything below is written with σ.  Expand φ = φ1 + φ2, η = η1 + η2
and Taylor-expand the free-surface conditions about z = 0:

    kinematic   η2_t − φ2_z = −η1_x φ1_x + η1 φ1_zz                 ≡ R_K
    dynamic     g η2 + φ2_t = −(½ (φ1_x² + φ1_z²) + η1 φ1_zt) + C    ≡ −R_D + C

with φ1 = Σ (g a_n/σ_n) cosh k_n(z+d)/cosh k_n d sin θ_n, η1 = Σ a_n cos θ_n.
Eliminating η2 gives the forced Cauchy–Poisson condition

    φ2_tt + g φ2_z = −g R_K − ∂t R_D   at z = 0,                        (*)

and Laplace's equation with φ2_z = 0 at z = −d gives φ2 ∝ cosh K(z+d)/cosh Kd.
The products in R_K, R_D split, by cos A cos B = ½[cos(A−B) + cos(A+B)] etc.,
into terms in θ_m ± θ_n.  Collecting both orders (m, n) and (n, m) of a pair, per
a_m a_n, the coefficients of cos(θ_m ± θ_n) in R_D and of sin(θ_m ± θ_n) in R_K are

    D± = ½ g² k_m k_n / (σ_m σ_n) ∓ ½ σ_m σ_n − ½ (σ_m² + σ_n²)          (1/s²)
    K± = ½ g (k_m ± k_n) (k_m/σ_m + k_n/σ_n)                             (1/(m s))

(:func:`dynamic_coefficient`, :func:`kinematic_coefficient`).  With
Ω = σ_m ± σ_n, K = |k_m ± k_n| and φ2 = B cosh K(z+d)/cosh Kd sin(θ_m ± θ_n),
(*) gives

    B = −(g K± + Ω D±) / (g K tanh Kd − Ω²)                              (1/s)

(:func:`potential_coefficient`; the denominator is the mismatch between the bound
pair and a free wave of the same K, non-zero for every pair except m = n in the
difference), and the dynamic condition gives

    E = (Ω B − D±) / g                                                   (1/m)

(:func:`elevation_coefficient`).  Written as a double sum over all ordered pairs,

    η2 = Σ_m Σ_n a_m a_n [G+_mn cos(θ_m + θ_n) + G−_mn cos(θ_m − θ_n)],
    φ2 = Σ_m Σ_n a_m a_n [H+_mn C+_mn(z) sin(θ_m + θ_n) + H−_mn C−_mn(z) sin(θ_m − θ_n)],
    C±_mn(z) = cosh(|k_m ± k_n| (z + d)) / cosh(|k_m ± k_n| d),

the transfer functions are G± = E±/2 (1/m, symmetric) and H± = B±/2 (1/s; H+
symmetric, H− antisymmetric), :func:`sum_transfer`, :func:`difference_transfer`.

* m = n, sum: G+_nn = k cosh kd (2 + cosh 2kd) / (4 sinh³ kd) and
  H+_nn = (3/8) σ cosh 2kd / sinh⁴ kd — the second harmonic of Stokes' second-order
  wave of amplitude a (Dean & Dalrymple 1991, §11.3, with H = 2a).
* m = n, difference: a constant.  It is left out (G−_nn = H−_nn = 0): the still-water
  level is the mean level and the Eulerian mean current is U, as in
  :mod:`wavecouple.services.waves.base`; the constant goes into the Bernoulli constant,
  C = ½U² + Σ a_n² σ_n² / (4 sinh² k_n d) (:func:`bernoulli_constant`).
* Δσ → 0 at finite depth: 2 G−_mn → −g (2 c_g/c − ½) / (g d − c_g²), the bound long
  wave of Longuet-Higgins & Stewart (1962).
* kd → ∞: G± → ±|k_m ± k_n|/4 (Longuet-Higgins 1963; Tayfun 1980), H+ → 0 and
  H−_mn → −max(σ_m, σ_n)/2 for the ordering sin(θ_m − θ_n) with σ_m > σ_n.

Evaluation
----------
With E_n = exp(iθ_n) every term is a bilinear form in E: the pair sum over N² pairs
at P points is an (N × N)·(N × P) matrix product.  The depth dependence factorises
too: cosh K(z+d)/cosh Kd = [e^{Kz} + e^{−K(z+2d)}] / (1 + e^{−2Kd}), and with
K = k_m + k_n (sum) or k_m − k_n (difference, m > n, k ascending) each exponential
is a product of per-component factors, so one real matrix product per chunk of
points serves the sum and difference pairs, both exponentials and all requested
quantities.  Only the pairs m ≥ n are kept: the sum pairs as the lower triangle
with the off-diagonal doubled, the difference pairs as the strict lower triangle
(factor 2).  Where a per-component factor e^{k |z + 2d|} could overflow (very deep
water, k·|z + 2d| > :data:`EXP_LIMIT`) the difference pairs are factorised in
blocks of small wavenumber range instead.  N = 128 components on 500 points: η
plus Φ̃ in ~20 ms on one core.
"""

from __future__ import annotations

import numpy as np

__all__ = ["dynamic_coefficient", "kinematic_coefficient", "potential_coefficient",
           "elevation_coefficient", "sum_transfer", "difference_transfer",
           "bernoulli_constant", "BoundWaves"]

#: largest exponent k·|z + 2d| (dimensionless) of the single-product evaluation; beyond
#: it (very deep water) the difference pairs are factorised blockwise
EXP_LIMIT = 700.0

#: largest (wavenumber range of a block) × |s| (dimensionless exponent) in the blockwise
#: factorised difference-frequency depth functions; e^{±EXP_SPAN/2} stays finite
EXP_SPAN = 1000.0

#: points evaluated at once by callers: keeps the (N × P) complex work arrays of a
#: chunk near cache size (256 points: ~30 % faster than 500 at once for N = 128)
CHUNK = 256


# ----------------------------------------------------------------------------------
# transfer functions (arrays broadcast; index m along one axis, n along another)
# ----------------------------------------------------------------------------------

def dynamic_coefficient(sigma_m, k_m, sigma_n, k_n, sign: int, g: float = 9.81):
    """D± (1/s²): coefficient, per a_m a_n and summed over both orders of the pair, of
    cos(θ_m ± θ_n) in ½(φ1_x² + φ1_z²) + η1 φ1_zt at z = 0.  ``sign`` = +1 or −1."""
    return (0.5 * g * g * k_m * k_n / (sigma_m * sigma_n) - sign * 0.5 * sigma_m * sigma_n
            - 0.5 * (sigma_m ** 2 + sigma_n ** 2))


def kinematic_coefficient(sigma_m, k_m, sigma_n, k_n, sign: int, g: float = 9.81):
    """K± (1/(m s)): coefficient, per a_m a_n and summed over both orders of the pair, of
    sin(θ_m ± θ_n) in −η1_x φ1_x + η1 φ1_zz at z = 0."""
    return 0.5 * g * (k_m + sign * k_n) * (k_m / sigma_m + k_n / sigma_n)


def potential_coefficient(sigma_m, k_m, sigma_n, k_n, sign: int, depth: float, g: float = 9.81):
    """B± (1/s, per a_m a_n): amplitude of φ2 ∝ cosh K(z+d)/cosh Kd sin(θ_m ± θ_n),
    both orders of the pair, B = −(g K± + Ω D±) / (g K tanh Kd − Ω²)."""
    om = sigma_m + sign * sigma_n
    kk = np.abs(k_m + sign * k_n)
    forcing = -(g * kinematic_coefficient(sigma_m, k_m, sigma_n, k_n, sign, g)
                + om * dynamic_coefficient(sigma_m, k_m, sigma_n, k_n, sign, g))
    return forcing / (g * kk * np.tanh(kk * depth) - om * om)


def elevation_coefficient(sigma_m, k_m, sigma_n, k_n, sign: int, b, g: float = 9.81):
    """E± (1/m, per a_m a_n): amplitude of η2 ∝ cos(θ_m ± θ_n), both orders of the pair, from the
    dynamic condition E = (Ω B − D±)/g with B from :func:`potential_coefficient`."""
    om = sigma_m + sign * sigma_n
    return (om * b - dynamic_coefficient(sigma_m, k_m, sigma_n, k_n, sign, g)) / g


def sum_transfer(sigma_m, k_m, sigma_n, k_n, depth: float, g: float = 9.81):
    """(G+ (1/m), H+ (1/s)): sum-frequency transfer functions of the double sum
    η2 ∋ a_m a_n G+ cos(θ_m + θ_n), φ2 ∋ a_m a_n H+ C+(z) sin(θ_m + θ_n)."""
    b = potential_coefficient(sigma_m, k_m, sigma_n, k_n, +1, depth, g)
    return 0.5 * elevation_coefficient(sigma_m, k_m, sigma_n, k_n, +1, b, g), 0.5 * b


def difference_transfer(sigma_m, k_m, sigma_n, k_n, depth: float, g: float = 9.81):
    """(G− (1/m), H− (1/s)): difference-frequency transfer functions of the double sum
    η2 ∋ a_m a_n G− cos(θ_m − θ_n), φ2 ∋ a_m a_n H− C−(z) sin(θ_m − θ_n).
    Zero where k_m = k_n (the mean level and mean flow are left out)."""
    sigma_m, k_m, sigma_n, k_n = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                                       for v in (sigma_m, k_m, sigma_n, k_n)))
    same = k_m == k_n
    with np.errstate(divide="ignore", invalid="ignore"):
        b = potential_coefficient(sigma_m, k_m, sigma_n, k_n, -1, depth, g)
        e = elevation_coefficient(sigma_m, k_m, sigma_n, k_n, -1, b, g)
    return np.where(same, 0.0, 0.5 * e), np.where(same, 0.0, 0.5 * b)


def inverse_sinh_squared(kd):
    """1/sinh²(kd), overflow free for large kd (dimensionless)."""
    q = np.exp(-2.0 * np.asarray(kd, dtype=float))
    return 4.0 * q / (1.0 - q) ** 2


def bernoulli_constant(amplitudes, sigmas, wavenumbers, depth: float, current: float = 0.0):
    """Earth-frame Bernoulli constant C (m²/s²) of the second-order sea,
    Φ_t + ½|∇Φ|² + g η = C on z = η, with the mean level at z = 0 and the Eulerian
    mean current U: C = ½U² + Σ a_n² σ_n² / (4 sinh² k_n d)."""
    a, s, k = (np.asarray(v, dtype=float) for v in (amplitudes, sigmas, wavenumbers))
    return 0.5 * current ** 2 + float(np.sum(0.25 * a * a * s * s * inverse_sinh_squared(k * depth)))


# ----------------------------------------------------------------------------------
# evaluation
# ----------------------------------------------------------------------------------

def _blocks(k: np.ndarray, span: float) -> list[tuple[int, int]]:
    """Contiguous index ranges [i0, i1) of ascending ``k`` whose range k[i1-1] − k[i0] ≤ span."""
    out, i0 = [], 0
    for i in range(1, k.size + 1):
        if i == k.size or k[i] - k[i0] > span:
            out.append((i0, i))
            i0 = i
    return out


def _stacked_bilinear(x: np.ndarray, w: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Σ_mn x_mp w_qmn y_np for every quantity q and point p.

    ``x`` (M, P) and ``y`` (N, P) complex, C-contiguous; ``w`` (Q, M, N) real.  The
    real matrix multiplies the interleaved real/imaginary parts of y (one real
    matrix product for all Q).  Returns (Q, P) complex.
    """
    q, m, n = w.shape
    wy = (w.reshape(q * m, n) @ np.ascontiguousarray(y).view(float)).view(complex)
    return np.einsum("mp,qmp->qp", x, wy.reshape(q, m, -1))


class BoundWaves:
    """Second-order bound-wave field of N linear components (see the module docstring).

    Keyword arguments (SI units): ``amplitudes`` a_n (m), ``sigmas`` σ_n (rad/s,
    intrinsic), ``wavenumbers`` k_n (rad/m, strictly ascending), ``depth`` d (m),
    ``g`` (m/s²), ``direction`` (±1).  The pair coefficients are computed once here
    (attributes ``g_plus``, ``g_minus`` (1/m), ``h_plus``, ``h_minus`` (1/s), (N, N)).
    :meth:`eta`, :meth:`potential`, :meth:`velocity` take the component phasors
    E = exp(iθ) with the components along the first axis, shape (N, P), and the
    heights z (m) of the P points.
    """

    def __init__(self, *, amplitudes, sigmas, wavenumbers, depth: float, g: float = 9.81,
                 direction: int = +1):
        a = np.asarray(amplitudes, dtype=float)
        s = np.asarray(sigmas, dtype=float)
        k = np.asarray(wavenumbers, dtype=float)
        if k.size > 1 and not np.all(np.diff(k) > 0):
            raise ValueError("second-order waves need strictly ascending wavenumbers")
        self.depth, self.g, self.direction = float(depth), float(g), int(direction)
        self.k = k
        d = self.depth
        sm, km, sn, kn = s[:, None], k[:, None], s[None, :], k[None, :]
        aa = a[:, None] * a[None, :]
        self.g_plus, self.h_plus = sum_transfer(sm, km, sn, kn, d, self.g)
        self.g_minus, self.h_minus = difference_transfer(sm, km, sn, kn, d, self.g)
        # sum pairs: the symmetric double sum folded onto m ≥ n (off-diagonal × 2)
        fold = 2.0 * np.tril(np.ones_like(aa), -1) + np.eye(k.size)
        kp = km + kn
        wp = fold * aa * self.h_plus / (1.0 + np.exp(-2.0 * kp * d))
        bp = np.exp(-kp * d)
        # difference pairs: strict lower triangle m > n (k_m > k_n), both orders → factor 2
        low = np.tril(np.ones_like(aa), -1)
        kd_ = (km - kn) * low
        wd = 2.0 * aa * self.h_minus * low / (1.0 + np.exp(-2.0 * kd_ * d))
        bd = np.exp(-kd_ * d)
        # η2 = Re Σ_m E_m ([G+ | G−] @ [E; Ē])_m
        self._eta_w = np.concatenate([fold * aa * self.g_plus, 2.0 * aa * self.g_minus * low], axis=1)
        dx = float(self.direction)
        # potential and velocity, with C = r (e^{Kz} + e^{−Kd} e^{−K(z+d)}) and S = r (e^{Kz} − …):
        # [sum | difference] weights per quantity, and the sign of the bottom exponential
        self._w = {"phi": (np.concatenate([wp, wd], axis=1)[None], np.array([1.0])),
                   "vel": (np.stack([np.concatenate([dx * kp * wp, dx * kd_ * wd], axis=1),
                                     np.concatenate([kp * wp, kd_ * wd], axis=1)]), np.array([1.0, -1.0]))}
        # the same split for the overflow-safe path: ((sum top, sum bottom), (difference top, bottom))
        self._w_blocks = {}
        for name, (w, sign) in self._w.items():
            ws, wdd = np.ascontiguousarray(w[:, :, :k.size]), np.ascontiguousarray(w[:, :, k.size:])
            sg = sign[:, None, None]
            self._w_blocks[name] = ((ws, ws * bp * sg), (wdd, wdd * bd * sg))

    def depth_factors(self, z: np.ndarray):
        """(e^{k_n z}, e^{−k_n (z + 2d)}) (dimensionless, (N, P)) at heights z (m, (P,)):
        cosh k(z+d)/cosh kd = (first + second) / (1 + e^{−2kd}), sinh likewise with −."""
        z = np.asarray(z, dtype=float)
        k = self.k[:, None]
        return np.exp(k * z), np.exp(-k * (z + 2.0 * self.depth))

    def _pair_sums(self, e: np.ndarray, z: np.ndarray, quantity: str, factors=None) -> np.ndarray:
        """Σ_mn W_mn C-type(z) E_m E_n (sum pairs) + Σ_{m>n} W_mn C-type(z) E_m Ē_n
        (difference pairs), per stacked weight of ``quantity``; (Q, P) complex.
        ``factors``: :meth:`depth_factors` at z, if the caller has them."""
        zmax = float(np.max(np.abs(z + self.depth))) + self.depth if z.size else 0.0
        if self.k[-1] * zmax > EXP_LIMIT:
            return self._pair_sums_blocks(e, z, quantity)
        # every e^{±k (z + d) ± k d} is finite: with e^{−K d} e^{−K(z+d)} = e^{−K(z+2d)}
        # = e^{∓k_m (z+2d)} e^{∓k_n (z+2d)}, top and bottom exponentials share the weights,
        # so one real matrix product serves all pairs, both exponentials and all quantities
        top, bot = self.depth_factors(z) if factors is None else factors
        w, sign = self._w[quantity]
        n, p = e.shape
        xt, xb = top * e, bot * e
        ec = np.conj(e)
        y = np.empty((2 * n, 2 * p), dtype=complex)
        y[:n, :p], y[:n, p:] = xt, xb                   # sum: e^{k_n s} E_n
        y[n:, :p], y[n:, p:] = ec / top, ec / bot       # difference: e^{−k_n s} Ē_n
        q = w.shape[0]
        r = (w.reshape(q * n, 2 * n) @ y.view(float)).view(complex).reshape(q, n, 2 * p)
        return (np.einsum("mp,qmp->qp", xt, r[:, :, :p])
                + sign[:, None] * np.einsum("mp,qmp->qp", xb, r[:, :, p:]))

    def _pair_sums_blocks(self, e: np.ndarray, z: np.ndarray, quantity: str) -> np.ndarray:
        """:meth:`_pair_sums` for very deep water (k d ≳ 350), where the per-component
        exponentials of the difference pairs are factorised blockwise to stay finite."""
        k = self.k[:, None]
        (sum_top, sum_bot), (dif_top, dif_bot) = self._w_blocks[quantity]
        out = np.zeros((sum_top.shape[0], e.shape[1]), complex)
        ec = np.conj(e)
        for s, ws, wd in ((z, sum_top, dif_top), (-(z + self.depth), sum_bot, dif_bot)):
            # sum pairs: e^{(k_m + k_n) s} = e^{k_m s} e^{k_n s}
            xs = np.exp(k * s) * e
            out += _stacked_bilinear(xs, ws, xs)
            # difference pairs (m > n): e^{(k_m − k_n) s} = e^{(k_m − κ) s} e^{−(k_n − κ) s}
            smax = float(np.max(np.abs(s))) if s.size else 0.0
            for i0, i1 in _blocks(self.k, EXP_SPAN / max(smax, 1e-300)):
                # inside the block, κ = its mid wavenumber: |exponents| ≤ EXP_SPAN/2
                kap = 0.5 * (self.k[i0] + self.k[i1 - 1])
                f = np.exp(s * (k[i0:i1] - kap))
                out += _stacked_bilinear(f * e[i0:i1], wd[:, i0:i1, i0:i1], ec[i0:i1] / f)
                if i0 > 0:
                    # the block's rows with all earlier components: κ = k[i0], factors ≤ 1 for s ≤ 0
                    xm = np.exp(s * (k[i0:i1] - self.k[i0])) * e[i0:i1]
                    yn = np.exp(-s * (k[:i0] - self.k[i0])) * ec[:i0]
                    out += _stacked_bilinear(xm, wd[:, i0:i1, :i0], yn)
        return out

    # -- public evaluation ----------------------------------------------------------
    def eta(self, e: np.ndarray) -> np.ndarray:
        """Second-order elevation η2 (m) at P points; ``e`` = exp(iθ), (N, P)."""
        return _stacked_bilinear(e, self._eta_w[None], np.concatenate([e, np.conj(e)]))[0].real

    def potential(self, e: np.ndarray, z: np.ndarray, factors=None) -> np.ndarray:
        """Second-order potential φ2 (m²/s) at P points of height z (m, (P,));
        ``factors``: :meth:`depth_factors` at z, if the caller has them."""
        return self._pair_sums(e, np.asarray(z, dtype=float), "phi", factors)[0].imag

    def velocity(self, e: np.ndarray, z: np.ndarray, factors=None):
        """Second-order velocity (u2, w2) (m/s) at P points of height z (m, (P,))."""
        r = self._pair_sums(e, np.asarray(z, dtype=float), "vel", factors)
        return r[0].real, r[1].imag
