"""Aggregation without scipy: Student-t and Wilson 95% intervals, sample efficiency.

The sampling unit of an interval is an independent run (one seed of one world): episodes of a
seed share the learned state, so they are not independent and are averaged first.
"""
import math

# Two-sided 95% critical values t_{0.975, df} for df = 1..30 (standard tables).
_T975 = (12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281,
         2.2010, 2.1788, 2.1604, 2.1448, 2.1314, 2.1199, 2.1098, 2.1009, 2.0930, 2.0860,
         2.0796, 2.0739, 2.0687, 2.0639, 2.0595, 2.0555, 2.0518, 2.0484, 2.0452, 2.0423)
Z975 = 1.959963984540054


def t_critical(df):
    """t_{0.975, df}: table for df <= 30, Cornish-Fisher expansion beyond (error < 1e-4)."""
    if df < 1:
        raise ValueError('df must be >= 1, got %r' % (df,))
    if df <= 30:
        return _T975[int(df) - 1]
    z = Z975
    return (z + (z ** 3 + z) / (4 * df) + (5 * z ** 5 + 16 * z ** 3 + 3 * z) / (96 * df ** 2)
            + (3 * z ** 7 + 19 * z ** 5 + 17 * z ** 3 - 15 * z) / (384 * df ** 3))


def mean_ci(values):
    """(mean, low, high, n) with a Student-t 95% interval; NaN values are dropped.

    With n = 1 the interval is (nan, nan); with n = 0 everything is nan.
    """
    v = [float(x) for x in values if x is not None and not math.isnan(float(x))]
    n = len(v)
    if n == 0:
        return math.nan, math.nan, math.nan, 0
    m = sum(v) / n
    if n == 1:
        return m, math.nan, math.nan, 1
    sd = math.sqrt(sum((x - m) ** 2 for x in v) / (n - 1))
    half = t_critical(n - 1) * sd / math.sqrt(n)
    return m, m - half, m + half, n


def wilson_ci(successes, n):
    """(proportion, low, high) with the Wilson 95% score interval."""
    if n <= 0:
        return math.nan, math.nan, math.nan
    p = successes / n
    z2 = Z975 * Z975
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z975 * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / (1 + z2 / n)
    return p, max(0.0, centre - half), min(1.0, centre + half)


def episodes_to_criterion(successes, window=10, rate=0.9):
    """First episode count e (1-based) at which the last ``window`` episodes reached ``rate``
    success; None when never reached (censored at len(successes))."""
    s = [1.0 if x else 0.0 for x in successes]
    need = rate * window - 1e-9
    for e in range(window, len(s) + 1):
        if sum(s[e - window:e]) >= need:
            return e
    return None


def censored_median(values, horizon):
    """Median of episode counts where None means 'not reached by ``horizon``'.

    Returns (median or None, n_reached, n). None in the median means more than half of the
    runs never reached the criterion (the median is then only known to exceed ``horizon``).
    """
    n = len(values)
    reached = sorted(v for v in values if v is not None)
    if n == 0:
        return None, 0, 0
    # censored runs sort after every reached one (they need more than `horizon` episodes)
    ordered = reached + [math.inf] * (n - len(reached))
    if n % 2:
        med = ordered[n // 2]
    else:
        a, b = ordered[n // 2 - 1], ordered[n // 2]
        med = (a + b) / 2 if math.isfinite(b) else math.inf
    return (None if math.isinf(med) else med), len(reached), n


def fmt_ci(mean, low, high, digits=2):
    """'m [lo, hi]' (or 'm' without an interval, '-' without a value)."""
    if mean is None or math.isnan(mean):
        return '-'
    f = '%.' + str(digits) + 'f'
    if low is None or math.isnan(low):
        return f % mean
    return (f + ' [' + f + ', ' + f + ']') % (mean, low, high)


def paired_differences(a, b):
    """Per-seed differences a[s] - b[s] over the seeds both dicts have (finite values only).

    ``a`` and ``b`` map a seed to one value (a run's mean); a seed missing or NaN on either
    side is dropped, so the comparison is paired over the shared seeds only.
    """
    out = []
    for seed in sorted(set(a) & set(b)):
        x, y = a[seed], b[seed]
        if x is None or y is None:
            continue
        x, y = float(x), float(y)
        if math.isfinite(x) and math.isfinite(y):
            out.append(x - y)
    return out


def paired_t(differences):
    """(mean difference, low, high, n) with the paired Student-t 95% interval.

    The interval excludes 0 exactly when a two-sided paired t test rejects at 5%.
    """
    return mean_ci(differences)


def wilcoxon_signed_rank(differences):
    """(W+, two-sided p, n used) of the Wilcoxon signed-rank test on paired differences.

    Zero differences are dropped (Wilcoxon's convention); tied |d| get their mean rank. The
    p-value is exact (the distribution of W+ under H0, every sign equally likely, by dynamic
    programming over the ranks, tied ranks included) up to n = 60, and from the normal
    approximation with the tie correction beyond. With no non-zero difference p = 1.
    """
    d = [float(x) for x in differences if x is not None and math.isfinite(float(x))]
    d = [x for x in d if x != 0.0]
    n = len(d)
    if n == 0:
        return 0.0, 1.0, 0
    order = sorted(range(n), key=lambda i: abs(d[i]))
    ranks = [0.0] * n
    i = 0
    while i < n:
        j = i
        while j + 1 < n and abs(d[order[j + 1]]) == abs(d[order[i]]):
            j += 1
        for k in range(i, j + 1):
            ranks[order[k]] = (i + j) / 2.0 + 1.0      # mean rank of the tie group
        i = j + 1
    w_plus = sum(r for r, x in zip(ranks, d) if x > 0)
    if n <= 60:
        doubled = [int(round(2 * r)) for r in ranks]   # ranks are multiples of 1/2
        total = sum(doubled)
        counts = [0] * (total + 1)
        counts[0] = 1
        for r in doubled:
            for s in range(total, r - 1, -1):
                counts[s] += counts[s - r]
        w2 = int(round(2 * w_plus))
        all_ = float(2 ** n)
        low = sum(counts[:w2 + 1]) / all_
        high = sum(counts[w2:]) / all_
        return w_plus, min(1.0, 2.0 * min(low, high)), n
    mean = n * (n + 1) / 4.0
    ties = {}
    for r in ranks:
        ties[r] = ties.get(r, 0) + 1
    var = n * (n + 1) * (2 * n + 1) / 24.0 - sum(t ** 3 - t for t in ties.values()) / 48.0
    z = (abs(w_plus - mean) - 0.5) / math.sqrt(var) if var > 0 else 0.0
    p = math.erfc(max(z, 0.0) / math.sqrt(2.0))
    return w_plus, min(1.0, p), n


def paired_comparison(a, b):
    """Paired summary of a - b over shared seeds: dict with the mean difference, its t 95%
    interval, the Wilcoxon p and a verdict ('a<b', 'a>b' or 'no difference' at 5% by the t
    interval)."""
    diff = paired_differences(a, b)
    m, lo, hi, n = paired_t(diff)
    w, p, n_w = wilcoxon_signed_rank(diff)
    if n >= 2 and hi < 0:
        verdict = 'a<b'
    elif n >= 2 and lo > 0:
        verdict = 'a>b'
    else:
        verdict = 'no difference'
    return dict(n=n, mean=m, low=lo, high=hi, wilcoxon_w=w, wilcoxon_p=p, wilcoxon_n=n_w,
                verdict=verdict)
