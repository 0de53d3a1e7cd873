"""The checked framing (SPEC.md, Sect. 1, "Checked framing"): one check symbol per message copy.

Rule: a codebook with ``link.check_modulus: q`` (q prime) appends to every message copy of data
pulse counts x_1..x_n one check symbol of k pulses, 1 <= k <= q, chosen so that

    k * 1 + sum_{i=1..n} x_i * (i + 1)  ==  0   (mod q),      1 <= n <= q - 2.

The weights 1 (check), 2, 3, ..., n + 1 (data) are distinct and non-zero mod q, so any single pulse
gained or lost in any symbol changes the sum by +-w != 0 and any exchange of two symbols whose
counts differ by less than q changes it by (w_i - w_j)(x_j - x_i) != 0. Units: pulse counts.

Per-kind modulus (``link.check_modulus_digit: q_d``): a copy whose data counts include a digit's
count uses q_d instead of q (``CheckRule.modulus``), so the check of a value costs (q_d + 1) / 2
pulses on average instead of (q + 1) / 2 (SPEC.md, "Per-kind modulus").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

from .errors import EncodeError


def is_prime(q: int) -> bool:
    return q >= 2 and all(q % d for d in range(2, int(q ** 0.5) + 1))


def max_data_symbols(q: int) -> int:
    """Longest message (data symbols) whose weights 2..n+1 stay distinct and non-zero mod q."""
    return q - 2


def weighted_sum(data_counts: Sequence[int], q: int) -> int:
    """sum x_i * (i + 1) mod q over the data symbols (i = 1..n)."""
    return sum(int(x) * (i + 2) for i, x in enumerate(data_counts)) % q


def check_count(data_counts: Sequence[int], q: int) -> int:
    """Pulse count k in 1..q of the check symbol for these data pulse counts."""
    n = len(data_counts)
    if not 1 <= n <= max_data_symbols(q):
        raise EncodeError(f"checked framing (modulus {q}) carries 1..{max_data_symbols(q)} symbols, got {n}")
    k = (-weighted_sum(data_counts, q)) % q
    return k if k else q


def verify(counts: Sequence[int], q: int) -> str | None:
    """None when ``counts`` (data counts, then the check count) pass the check, else the reason."""
    if len(counts) < 2:
        return f"{len(counts)} symbol(s): a checked copy has at least one symbol and the check"
    data, k = counts[:-1], int(counts[-1])
    if len(data) > max_data_symbols(q):
        return f"{len(data)} data symbols: more than the checked framing carries ({max_data_symbols(q)})"
    if not 1 <= k <= q:
        return f"check symbol has {k} pulses, outside 1..{q}"
    if (k + weighted_sum(data, q)) % q:
        return f"check symbol {k} does not match the message (modulus {q})"
    return None


def undetected_probability(data_counts: Sequence[int], q: int, eps: float) -> float:
    """P(check passes | some pulse lost) x P(some pulse lost): the undetected-error probability of one copy.

    Model (SPEC.md, Sect. 1): every pulse of every symbol (check included) is lost independently
    with probability ``eps``; a symbol keeps at least one pulse (a vanished symbol changes the copy's
    structure and is a separate event). Computed exactly by convolving, over the symbols, the
    distribution of w_i * l_i mod q (l_i ~ Binomial(x_i, eps) conditioned on l_i < x_i).
    """
    from math import comb

    counts = list(data_counts) + [check_count(data_counts, q)]
    weights = [i + 2 for i in range(len(data_counts))] + [1]
    dist = [0.0] * q
    dist[0] = 1.0
    p_none = 1.0
    for x, w in zip(counts, weights):
        pl = [comb(x, l) * eps ** l * (1 - eps) ** (x - l) for l in range(x)]  # l = x (vanished) excluded
        p_none *= pl[0]
        new = [0.0] * q
        for r, pr in enumerate(dist):
            if pr:
                for l, p in enumerate(pl):
                    new[(r + w * l) % q] += pr * p
        dist = new
    return dist[0] - p_none


@dataclass(frozen=True)
class CheckRule:
    """Which modulus a copy uses: ``q_digit`` when any data count is a digit's count, else ``q``."""

    q: int
    q_digit: int | None = None
    digit_counts: frozenset[int] = frozenset()

    def modulus(self, data_counts: Sequence[int]) -> int:
        if self.q_digit is not None and any(int(x) in self.digit_counts for x in data_counts):
            return self.q_digit
        return self.q

    def check_count(self, data_counts: Sequence[int]) -> int:
        return check_count(data_counts, self.modulus(data_counts))

    def verify(self, counts: Sequence[int]) -> str | None:
        """As ``verify``, with the modulus chosen from the received data counts (the check last)."""
        if len(counts) < 2:
            return verify(counts, self.q)
        return verify(counts, self.modulus(counts[:-1]))


def rule_of(cb) -> CheckRule | None:
    """The check rule of codebook ``cb`` (its effective counts), None when it has no check."""
    L = cb.link
    if L.check_modulus is None:
        return None
    digits = frozenset(s.pulses for s in cb.symbols if s.kind == "digit")
    return CheckRule(L.check_modulus, L.check_modulus_digit, digits)


def undetected_probability_gl(data_counts: Sequence[int], q: int, eps_loss: float, eps_gain: float,
                              max_gain: int | None = None) -> float:
    """Undetected-error probability of one copy with pulse losses and gains (SPEC.md, Sect. 1).

    Model: every pulse is lost independently with probability ``eps_loss``; independently, every
    pulse of a symbol brings an extra pulse with probability ``eps_gain`` (a split pulse or a stray
    one inside the symbol), so symbol i changes by D_i = G_i - L_i, G_i ~ Binomial(x_i, eps_gain)
    (truncated at ``max_gain`` pulses when given, else exact), L_i ~
    Binomial(x_i, eps_loss) with L_i < x_i + G_i. The copy passes iff sum w_i D_i == 0 (mod q) with
    the weights of the check (1 for the check symbol, i + 1 for data symbol i) and some D_i != 0.
    Exact convolution of the per-symbol distributions of w_i D_i mod q. Same-modulus only: a copy
    whose error changes which modulus applies (``CheckRule``) is counted by the Monte-Carlo run.
    """
    from math import comb

    counts = list(data_counts) + [check_count(data_counts, q)]
    weights = [i + 2 for i in range(len(data_counts))] + [1]
    dist = [0.0] * q
    dist[0] = 1.0
    p_none = 1.0
    for x, w in zip(counts, weights):
        pl = [comb(x, l) * eps_loss ** l * (1 - eps_loss) ** (x - l) for l in range(x + 1)]
        pg = [comb(x, g) * eps_gain ** g * (1 - eps_gain) ** (x - g) for g in range(min(x, x if max_gain is None else max_gain) + 1)]
        pd: dict[int, float] = {}
        for g, a in enumerate(pg):
            for l, b in enumerate(pl):
                if l < x + g:  # the symbol keeps a pulse
                    pd[g - l] = pd.get(g - l, 0.0) + a * b
        p_none *= pd.get(0, 0.0)
        new = [0.0] * q
        for r, pr in enumerate(dist):
            if pr:
                for d, p in pd.items():
                    new[(r + w * d) % q] += pr * p
        dist = new
    return dist[0] - p_none


# -- per message: copies that pass the check and agree (SPEC.md Sect. 1, "Per message") ----------


def _symbol_errors(x: int, eps_loss: float, eps_gain: float, max_gain: int | None = None) -> dict[int, float]:
    """P(D = d and x + d >= 1) for one symbol of x sent pulses: D = G - L, G ~ Binomial(x, eps_gain)
    (at most ``max_gain``), L ~ Binomial(x, eps_loss), independent; a symbol that keeps no pulse
    (x + d = 0, a structure error) is left out."""
    from math import comb

    top = x if max_gain is None else min(x, max_gain)
    pl = [comb(x, l) * eps_loss ** l * (1 - eps_loss) ** (x - l) for l in range(x + 1)]
    pg = [comb(x, g) * eps_gain ** g * (1 - eps_gain) ** (x - g) for g in range(top + 1)]
    pd: dict[int, float] = {}
    for g, a in enumerate(pg):
        for l, b in enumerate(pl):
            if l < x + g:
                pd[g - l] = pd.get(g - l, 0.0) + a * b
    return pd


def undetected_power_sum(data_counts: Sequence[int], rule: CheckRule, eps_loss: float, eps_gain: float,
                         power: int = 1, max_gain: int | None = None) -> float:
    """S_j = sum over error vectors e != 0 that pass ``rule.verify`` of P(e)^j (j = ``power``).

    The copy sent is ``data_counts`` (pulse counts, a drone header included) and the check
    ``rule.check_count(data_counts)``; the copy received has counts x_i + e_i, and e passes when
    every symbol keeps a pulse (x_i + e_i >= 1: the copy's structure stays) and ``rule.verify``
    accepts the received counts: the modulus chosen from the *received* data counts (``q_digit``
    when one of them is a digit's count, else ``q``; so a switch of modulus is counted exactly),
    n <= modulus - 2, the received check count in 1..modulus and the weighted sum 0 mod modulus.
    Model: every pulse is lost independently with probability ``eps_loss`` and brings an extra
    pulse with probability ``eps_gain`` (``_symbol_errors``), so P(e) = prod_i P(D_i = e_i).

    S_1 is the per-copy undetected-error probability. S_j for j >= 2 is the probability that j
    independent copies carry the *same* undetected error. P(e)^j factorises over the symbols like
    P(e), so one dynamic programme over the symbols computes every S_j exactly: its state is (any
    received data count a digit's, weighted sum mod q, weighted sum mod q_digit), each symbol's
    error distribution raised to the power j, and whether any symbol has an error yet (e = 0, the
    copy sent, is never counted; subtracting it would cancel every digit of a small S_j).
    """
    import numpy as np

    data = [int(x) for x in data_counts]
    n, q = len(data), rule.q
    qd = rule.q_digit if rule.q_digit is not None else 1
    k = rule.check_count(data)
    # A[z, f, a, b]: z = 1 when some symbol so far has an error (so e = 0 is never formed and then
    # subtracted, which would lose every digit of a small S_j), f = 1 when some received data count
    # is a digit's, a and b the weighted sums of the received counts mod q and mod q_digit
    A = np.zeros((2, 2, q, qd))
    A[0, 0, 0, 0] = 1.0
    for i, x in enumerate(data):
        w = i + 2
        new = np.zeros_like(A)
        for d, p in _symbol_errors(x, eps_loss, eps_gain, max_gain).items():
            c = x + d
            moved = np.roll(A, ((w * c) % q, (w * c) % qd), axis=(2, 3)) * p ** power
            if d:
                moved = np.stack([np.zeros_like(moved[0]), moved[0] + moved[1]])
            if rule.q_digit is not None and c in rule.digit_counts:
                moved = np.stack([np.zeros_like(moved[:, 0]), moved[:, 0] + moved[:, 1]], axis=1)
            new += moved
        A = new
    total = 0.0
    for d, p in _symbol_errors(k, eps_loss, eps_gain, max_gain).items():
        kk = k + d
        B = A[1] if d == 0 else A[0] + A[1]  # e != 0: an error in the data, or in the check
        s = 0.0
        if rule.q_digit is not None and 1 <= kk <= rule.q_digit and n <= max_data_symbols(rule.q_digit):
            s += B[1, :, (-kk) % qd].sum()
        if 1 <= kk <= q and n <= max_data_symbols(q):
            s += B[0, (-kk) % q, :].sum()
        total += s * p ** power
    return float(total)


def wrong_message_probability(data_counts: Sequence[int], rule: CheckRule, eps_loss: float, eps_gain: float,
                              copies: int, max_gain: int | None = None) -> float:
    """Upper bound on P(a wrong message is reported ok) when ``copies`` copies of the same sent
    counts are voted and two copies that passed the check must agree (SPEC.md Sect. 1, "Per message").

    The copies are independent under the per-pulse model of ``undetected_power_sum``. Two copies
    agree on a wrong content only when both carry the *same* error vector e (same received data
    counts, hence the same check count), so a wrong ok message needs some e != 0 that passes the
    check in at least two copies: P <= sum over e of P(N_e >= 2), N_e ~ Binomial(copies, P(e)),
    and since 1 - (1-p)^N - N p (1-p)^(N-1) = sum_{j=2..N} (-1)^j (j-1) C(N, j) p^j,

        P_wrong <= sum_{j=2..N} (-1)^j (j - 1) C(N, j) S_j   <=   C(N, 2) S_2.

    For N = 3 (one LED's R = 3 copies) the events "N_e >= 2" for different e are disjoint and a
    content with two of three copies is the vote's winner, so 3 S_2 - 2 S_3 is then exactly the
    probability that the check and the agreement rule let a wrong message through (what the
    decoder's interpretation of the symbols rejects on top is not credited). Use N = R for a
    per-LED message, N = R x P for the mode-1 vote across P LEDs (every LED sends the same counts).
    """
    from math import comb

    s2 = undetected_power_sum(data_counts, rule, eps_loss, eps_gain, 2, max_gain)
    total = comb(copies, 2) * s2
    for j in range(3, copies + 1):  # |terms| fall fast (S_j <= S_2^(j/2)): stop once they are negligible
        term = (-1) ** j * (j - 1) * comb(copies, j) * undetected_power_sum(data_counts, rule, eps_loss, eps_gain, j,
                                                                              max_gain)
        total += term
        if abs(term) <= 1e-12 * total:
            break
    return min(max(total, 0.0), comb(copies, 2) * s2)
