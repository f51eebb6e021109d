#!/usr/bin/python3
"""The virtual cell's plot from the series cell-report writes (follow.csv, follow_lag.csv,
spans.csv, answers.csv, figures.csv in SERIES_DIR).

    /usr/bin/python3 plot_cell_report.py SERIES_DIR OUT.png

Needs Debian's python3-matplotlib (scripts/bootstrap.sh installs it). Panels: the hand's and the
robot's paths at true scale (base frame y-z, the plane facing the cameras, and x-y from above),
the following error over time with the hidden spans and those where a limit cut the motion
shaded, and the RSI answer-time histogram.
"""
import csv
import os
import sys
import textwrap

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def column(rows, name):
    return [float(r[name]) for r in rows]


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: plot_cell_report.py SERIES_DIR OUT.png")
    d, png = sys.argv[1], sys.argv[2]
    follow = read(os.path.join(d, "follow.csv"))
    lagged = read(os.path.join(d, "follow_lag.csv"))
    spans = read(os.path.join(d, "spans.csv"))
    answers = column(read(os.path.join(d, "answers.csv")), "answer_us")
    fig_vals = {r["name"]: r["value"] for r in read(os.path.join(d, "figures.csv"))}

    plt.rcParams.update({"font.size": 9, "axes.titlesize": 10, "axes.titleweight": "bold"})
    fig = plt.figure(figsize=(15, 8.2), dpi=100)
    grid = fig.add_gridspec(2, 3, width_ratios=[1.0, 1.0, 1.5], height_ratios=[1.0, 1.0],
                            left=0.05, right=0.98, top=0.9, bottom=0.07, wspace=0.28,
                            hspace=0.38)
    hand_colour, robot_colour = "#2a9d3a", "#1f5fbf"

    # Paths at true scale, centred on the hand's path; both panels share one scale.
    t = column(follow, "t_s")
    hand = {k: column(follow, "hand_" + k) for k in "xyz"}
    robot = {k: column(follow, "robot_" + k) for k in "xyz"}
    if t:
        centre = {k: 0.5 * (min(hand[k]) + max(hand[k])) for k in "xyz"}
        half = 1.08 * max(max(abs(v - centre[k]) for v in hand[k] + robot[k]) for k in "xyz")
        half = max(half, 5.0)
    for pos, (h, v, title) in enumerate([("y", "z", "seen from the cameras (base y-z)"),
                                         ("y", "x", "seen from above (base y-x)")]):
        ax = fig.add_subplot(grid[pos, 0])
        if t:
            ax.plot(hand[h], hand[v], color=hand_colour, lw=2.2, alpha=0.55, label="hand")
            ax.plot(robot[h], robot[v], color=robot_colour, lw=0.9, label="robot (actual)")
            ax.set_xlim(centre[h] - half, centre[h] + half)
            ax.set_ylim(centre[v] - half, centre[v] + half)
        ax.set_aspect("equal")
        ax.set_title("Paths " + title)
        ax.set_xlabel(f"base {h} (mm)")
        ax.set_ylabel(f"base {v} (mm)")
        ax.grid(alpha=0.3)
        if t:
            ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
        else:
            ax.text(0.5, 0.5, "the robot was never engaged", ha="center", va="center",
                    transform=ax.transAxes)

    # Following error over time.
    ax = fig.add_subplot(grid[0, 1:3])
    shaded = set()
    for s in spans:
        kind = s["kind"]
        colour, label = (("#b0b0b0", "marker hidden") if kind == "hidden" else
                         ("#f4a259", "a limit cut the motion"))
        ax.axvspan(float(s["start_s"]), float(s["end_s"]), color=colour, alpha=0.35, lw=0,
                   label=None if kind in shaded else label)
        shaded.add(kind)
    err = column(follow, "err_mm")
    ax.plot(t, err, color="#c0392b", lw=0.9,
            label=f"at zero lag (RMS {float(fig_vals['zero_lag_rms_mm']):.2f} mm, "
                  f"max {float(fig_vals['zero_lag_max_mm']):.2f} mm)")
    if lagged:
        ax.plot(column(lagged, "t_s"), column(lagged, "err_mm"), color="#555555", lw=0.7,
                alpha=0.8,
                label=f"at the best-fit lag {float(fig_vals['best_lag_ms']):+.0f} ms "
                      f"(RMS {float(fig_vals['best_lag_rms_mm']):.2f} mm)")
    ax.set_title("Following error: robot actual pose vs the hand (base frame)")
    ax.set_xlabel("time since engage (s)")
    ax.set_ylabel("error (mm)")
    # Scaled to the counted cycles (what the figures measure), room above for the legend: the
    # error while the marker is hidden (the robot holds, the hand goes on) or at engage is tens
    # of mm and would flatten the rest; it goes off the scale, and the plot says so.
    counted = [e for e, c in zip(err, column(follow, "counted")) if c > 0.5]
    top = max(counted + [0.5]) if counted else max(err + [1.0])
    ax.set_ylim(0, 1.35 * top)
    off = max(err + [0.0])
    if off > 1.35 * top:
        ax.set_xlabel(f"time since engage (s); the uncounted spans (hidden marker, engage) go off "
                      f"the scale, up to {off:.0f} mm")
    if t:
        ax.set_xlim(t[0], t[-1])
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85, ncol=2)

    # Answer-time histogram.
    ax = fig.add_subplot(grid[1, 1])
    if answers:
        top = max(answers)
        bins = [i * max(top, 100.0) / 60 for i in range(61)]
        ax.hist(answers, bins=bins, color=robot_colour, alpha=0.85)
        ax.set_yscale("log")
    ax.set_title("RSI answer time (telegram in to answer out)")
    ax.set_xlabel("answer time (µs); the cycle is 4000 µs")
    ax.set_ylabel("cycles (log)")
    ax.grid(alpha=0.3)

    # The figures, wrapped at word boundaries.
    ax = fig.add_subplot(grid[1, 2])
    ax.axis("off")
    lines = [
        f"Following error at zero lag: RMS {float(fig_vals['zero_lag_rms_mm']):.2f} mm, "
        f"max {float(fig_vals['zero_lag_max_mm']):.2f} mm",
        f"At the best-fit lag ({float(fig_vals['best_lag_ms']):+.0f} ms): RMS "
        f"{float(fig_vals['best_lag_rms_mm']):.2f} mm, max "
        f"{float(fig_vals['best_lag_max_mm']):.2f} mm",
        f"Pose error vs truth (matched by {fig_vals['pose_match']}): RMS "
        f"{float(fig_vals['pose_rms_mm']):.3f} mm, max {float(fig_vals['pose_max_mm']):.3f} mm; "
        f"{fig_vals['poses_over_limit']} of {fig_vals['poses']} poses over 0.1 mm",
        f"Late RSI answers: {fig_vals['answers_late']} of {fig_vals['cycles']} cycles",
    ]
    if "limit_cycles" in fig_vals:
        lines.append(f"Cycles a limit (box, rotation, speed) cut the motion: "
                     f"{fig_vals['limit_cycles']} of {fig_vals['counted_cycles']} counted")
        if "shaped_cycles" in fig_vals:
            lines.append(f"Cycles shaped only by the acceleration / jerk profile: "
                         f"{fig_vals['shaped_cycles']}")
    else:
        lines.append("Cycles a limit cut the motion: unknown (no rsisink cycle-log)")
    text = "\n".join(textwrap.fill(s, width=62, break_long_words=False,
                                   subsequent_indent="    ") for s in lines)
    ax.text(0.0, 1.0, text, va="top", ha="left", fontsize=10, linespacing=1.6,
            transform=ax.transAxes)
    ax.set_title("Figures", loc="left")

    fig.suptitle("Virtual cell: the robot following the hand", fontsize=14, fontweight="bold",
                 y=0.985)
    fig.savefig(png)


if __name__ == "__main__":
    main()
