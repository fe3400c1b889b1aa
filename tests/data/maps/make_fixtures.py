#!/usr/bin/env python3
"""Regenerates the tiny map fixtures of tests/map (map_server YAML + binary PGM, image row 0 = top).

box:      40 x 30 cells, 0.1 m, one-cell occupied border, origin (-1.0, -0.5, 0).
          Free interior: map x in [0.1, 3.9], y in [0.1, 2.9] (inner wall faces).
circle:   61 x 61 cells, 0.05 m, free where the cell centre is within 25 cells of the image centre
          (cell 30, 30), occupied elsewhere; origin (0, 0, 0).
corridor: 120 x 24 cells, 0.05 m: rows 0..3 (image top) unknown (205), rows 20..23 occupied,
          free in between (map y in [0.2, 1.0]); a 2-cell occupied block at columns 80..81 across
          the corridor (map x in [4.0, 4.1]); columns 0 and 119 occupied.
corridor_rotated: the corridor image with origin (2.0, -1.0, 0.5 rad).
"""
import os

HERE = os.path.dirname(os.path.abspath(__file__))
FREE, OCC, UNK = 254, 0, 205


def write(name, img, res, origin):
    h, w = len(img), len(img[0])
    with open(os.path.join(HERE, name + ".pgm"), "wb") as f:
        f.write(b"P5\n%d %d\n255\n" % (w, h))
        f.write(bytes(v for row in img for v in row))


def yaml(name, image, res, origin):
    with open(os.path.join(HERE, name + ".yaml"), "w") as f:
        f.write("image: %s.pgm\nresolution: %r\norigin: [%r, %r, %r]\nnegate: 0\n"
                "occupied_thresh: 0.65\nfree_thresh: 0.196\n" % (image, res, *origin))


box = [[OCC if r in (0, 29) or c in (0, 39) else FREE for c in range(40)] for r in range(30)]
write("box", box, 0.1, None)
yaml("box", "box", 0.1, (-1.0, -0.5, 0.0))

circle = [[FREE if (c - 30) ** 2 + (r - 30) ** 2 <= 25 ** 2 else OCC for c in range(61)] for r in range(61)]
write("circle", circle, 0.05, None)
yaml("circle", "circle", 0.05, (0.0, 0.0, 0.0))

corr = []
for r in range(24):
    row = []
    for c in range(120):
        if r <= 3:
            v = UNK
        elif r >= 20:
            v = OCC
        elif c in (0, 119, 80, 81):
            v = OCC
        else:
            v = FREE
        row.append(v)
    corr.append(row)
write("corridor", corr, 0.05, None)
yaml("corridor", "corridor", 0.05, (0.0, 0.0, 0.0))
yaml("corridor_rotated", "corridor", 0.05, (2.0, -1.0, 0.5))
