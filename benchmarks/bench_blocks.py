"""The general block path alone: ``run_block`` over blocks lexed beforehand.

``bench_interpreter.py`` and ``bench_language.py`` barely reach the block interpreter
(their lines take the fast path or the language's short way for G0/G1: two and five
blocks of a million lines). This one runs ``--blocks`` blocks the fast path does not
take, in G91 so that they close a loop: a G2 arc with an S word, G1 moves with M8, T and
G94 M9, lexed once, then executed by :meth:`Interpreter.run_block` in a loop, with no
lexing and no program driver around it. Prints µs per block (CPU time, best of
``--repeat`` runs): what the modal groups, the checks of unused words and the motion
codes cost per block.

    python benchmarks/bench_blocks.py [--blocks N] [--repeat K]
"""

from __future__ import annotations

import argparse
import math
import time

from pkmcheck.gcode.lexer import Block, lex_line
from pkmcheck.gcode.lines import LineInterpreter
from pkmcheck.kinematics.machine import load_machine


def generate(blocks: int) -> list[Block]:
    """``blocks`` blocks after a preamble, four kinds in turn, lexed."""
    lines = ["G21 G90 G17 G64", "G0 Z5", "G1 F1200 X0 Y0 Z-1", "G91"]
    for i in range(blocks // 4):
        lines += [f"G2 X0.5 Y0 I0.25 J0 S{1000 + i % 7}", "G1 X0.1 Y0.2 M8",
                  f"G1 X-0.1 Y-0.2 T{i % 3}", "G1 G94 X-0.5 F1200 M9"]
    out = []
    for k, text in enumerate(lines):
        block = lex_line(text, k + 1, [])
        assert block is not None, text
        out.append(block)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--blocks", type=int, default=80_000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    machine = load_machine("isotropic")
    blocks = generate(args.blocks)
    best = math.inf
    for _ in range(args.repeat):
        interp = LineInterpreter(machine, None, "bench.nc", capacity=len(blocks) + 16)
        run = interp.run_block
        c0 = time.process_time()
        for block in blocks:
            run(block)
        best = min(best, time.process_time() - c0)
        assert not interp.diags, interp.diags[:3]
    print(f"blocks: {len(blocks)}  motions: {interp.out.count}  run_block: {best:.3f} s "
          f"CPU  ->  {best / len(blocks) * 1e6:.2f} us/block "
          f"({len(blocks) / best:,.0f} blocks/s)")


if __name__ == "__main__":
    main()
