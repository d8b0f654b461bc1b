"""`python -m companion.reproduce`: the same as `companion reproduce`."""

import argparse

from companion.reproduce import configure, run

p = argparse.ArgumentParser(prog="companion reproduce", description="rerun the paper's "
                            "comparisons into a Markdown report")
configure(p)
raise SystemExit(run(p.parse_args()))
