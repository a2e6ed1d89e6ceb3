#!/usr/bin/env python3
"""One SVG of many track maps (`sim generate`'s gen-SEED.svg), in a grid.

    scripts/track_sheet.py --columns 4 --out docs/generated-courses.svg DIR/gen-*.svg

Each map keeps its own viewBox and is drawn into a square cell, so the
sheet is a single self-contained file (a browser shows it as an image).
"""

import argparse
import re
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("maps", nargs="+", help="SVG maps, in sheet order")
    ap.add_argument("--columns", type=int, default=4)
    ap.add_argument("--cell", type=int, default=300, help="cell size, px")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    cells = []
    for i, path in enumerate(a.maps):
        text = open(path).read()
        opening = re.search(r"<svg\b[^>]*>", text)
        if not opening or "viewBox" not in opening.group(0):
            sys.exit(f"{path}: not an SVG map with a viewBox")
        view = re.search(r'viewBox="([^"]*)"', opening.group(0)).group(1)
        x, y = (i % a.columns) * a.cell, (i // a.columns) * a.cell
        body = text[opening.end():text.rindex("</svg>")]
        cells.append(f'<svg x="{x}" y="{y}" width="{a.cell}" height="{a.cell}" viewBox="{view}">{body}</svg>')
    rows = -(-len(cells) // a.columns)
    with open(a.out, "w") as f:
        f.write(f'<svg xmlns="http://www.w3.org/2000/svg" width="{a.columns * a.cell}" height="{rows * a.cell}">\n')
        f.write("\n".join(cells))
        f.write("\n</svg>\n")


if __name__ == "__main__":
    main()
