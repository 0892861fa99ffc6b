"""Helpers shared by flexdem's plot scripts (the same look in every figure)."""
import sys


def fail(script, msg):
    print(f"{script}: error: {msg}", file=sys.stderr)
    sys.exit(1)


def style(ax, xlabel, ylabel, title):
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
