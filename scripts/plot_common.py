"""Helpers shared by flexdem's plot scripts (the same look in every figure)."""
import os
import sys


class InputError(Exception):
    """A missing or malformed input: `run` prints it and exits with status 1."""


def fail(script, msg):
    print(f"{script}: error: {msg}", file=sys.stderr)
    sys.exit(1)


def style(ax, xlabel, ylabel, title):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)


def paper_style(plt):
    """Font sizes, grid and 200 dpi output of the specimen figures."""
    plt.rcParams.update({
        "font.size": 11, "axes.labelsize": 12, "axes.titlesize": 12, "legend.fontsize": 10,
        "xtick.labelsize": 10, "ytick.labelsize": 10, "axes.grid": True, "grid.alpha": 0.3,
        "savefig.dpi": 200, "figure.dpi": 100,
    })


def dir_argument(argv, usage):
    """The one argument DIR of a script that reads and writes in a folder; None (after printing
    `usage`) for a wrong call or -h. Raises InputError when DIR is not a folder."""
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        sys.stderr.write(usage)
        return None
    if not os.path.isdir(argv[1]):
        raise InputError(f"{argv[1]}: not a directory")
    return argv[1]


def run(prog, main):
    """sys.exit(main(sys.argv)), an InputError ending the script with its message and status 1."""
    try:
        sys.exit(main(sys.argv))
    except InputError as e:
        sys.stderr.write(f"{prog}: error: {e}\n")
        sys.exit(1)
