"""Write ``examples/philosophers-5.pnml``: the Model Checking Contest's dining philosophers for
five (each picks either fork first), a standard PNML P/T net for ``gozone validate --pnml``.

    .venv/bin/python examples/make_philosophers.py [N] [OUT.pnml]

The net is :func:`petri.generators.philosophers`, built from the contest's model description
(Think, Fork, Catch1, Catch2, Eat; 3**N reachable markings, safe, and two deadlocks:
every philosopher holding the fork on the same side) and written by
this project, so the file ships under the project's licence; the contest's own files
(``Philosophers-PT-000005/model.pnml`` on mcc.lip6.fr) read the same way.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from petri.generators import philosophers  # noqa: E402
from petri.pnml import write_pnml  # noqa: E402


def main(argv) -> int:
    n = int(argv[0]) if argv else 5
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parent / \
        f"philosophers-{n}.pnml"
    write_pnml(philosophers(n), out)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
