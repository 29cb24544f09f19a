"""The latency figures of viewer_e2e.py: summaries, the ctest sanity limits, and the
benchmark's markdown table against the viewer's targets."""
import math
import statistics


TARGETS = {  # ms; the figures `wvol view` aims at (bench mode prints them beside the results)
    "moving_median": 50, "moving_p95": 100, "still_median": 300, "slice_median": 30,
    "first_frame": 1000,
}
SANITY = {  # ms; what ctest asserts on a noisy shared machine
    "moving_median": 2000, "still_max": 5000, "slice_max": 5000, "first_frame": 10000,
}


def percentile(values, q):
    """Nearest-rank percentile."""
    s = sorted(values)
    return s[max(0, math.ceil(q / 100.0 * len(s)) - 1)]


def summary(values):
    if not values:
        return None
    return {"median": statistics.median(values), "p95": percentile(values, 95), "n": len(values),
            "max": max(values)}


def fmt_ms(x):
    return "-" if x is None else (f"{x:.0f}" if x >= 100 else f"{x:.1f}")


def bench_table(results):
    """Markdown: one row per figure and transfer function, against the targets."""
    rows = ["| figure | tf | median ms | p95 ms | n | target | met |", "|---|---|---|---|---|---|---|"]
    for tf, fig in results:
        for key, label, target, on in (("moving", "moving frame", "<= 50 median, <= 100 p95", None),
                                       ("still", "still frame after release", "<= 300", "median"),
                                       ("slice", "slice step", "<= 30 median", "median")):
            s = fig[key]
            if not s:
                rows.append(f"| {label} | {tf} | - | - | 0 | {target} | no data |")
                continue
            if key == "moving":
                met = s["median"] <= TARGETS["moving_median"] and s["p95"] <= TARGETS["moving_p95"]
            else:
                met = s["median"] <= TARGETS[f"{key}_median"]
            rows.append(f"| {label} | {tf} | {fmt_ms(s['median'])} | {fmt_ms(s['p95'])} | {s['n']} | "
                        f"{target} | {'yes' if met else 'NO'} |")
        ff = fig["first_frame"]
        rows.append(f"| first frame from spawn | {tf} | {fmt_ms(ff)} | - | 1 | <= 1000 | "
                    f"{'yes' if ff <= TARGETS['first_frame'] else 'NO'} |")
    return "\n".join(rows)


def sanity_failures(fig):
    out = []
    if fig["first_frame"] > SANITY["first_frame"]:
        out.append(f"first frame {fig['first_frame']:.0f} ms after the spawn (sanity limit {SANITY['first_frame']} ms)")
    if fig["still"] and fig["still"]["max"] > SANITY["still_max"]:
        out.append(f"a still frame took {fig['still']['max']:.0f} ms (sanity limit {SANITY['still_max']} ms)")
    if fig["slice"] and fig["slice"]["max"] > SANITY["slice_max"]:
        out.append(f"a slice took {fig['slice']['max']:.0f} ms (sanity limit {SANITY['slice_max']} ms)")
    if fig["moving"] and fig["moving"]["median"] > SANITY["moving_median"]:
        out.append(f"moving frames' median {fig['moving']['median']:.0f} ms (sanity limit {SANITY['moving_median']} ms)")
    return out


def print_figures(label, fig):
    parts = []
    for key in ("moving", "still", "slice"):
        s = fig[key]
        parts.append(f"{key} " + ("-" if not s else f"median {fmt_ms(s['median'])} p95 {fmt_ms(s['p95'])} ms (n {s['n']})"))
    print(f"  {label}: " + "; ".join(parts) + f"; first frame {fig['first_frame']:.0f} ms; PSNR {fig['psnr']:.2f} dB", flush=True)
