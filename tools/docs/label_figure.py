#!/usr/bin/python3
"""Draws a labelled scan's masks and keypoints over its frames, for the README (numpy + Open3D's image IO only).

  tools/docs/label_figure.py SCAN OUT.png [--frames 0,10,20,30]

Each tile: the colour frame, the visible mask's outline (green) and the full mask's (yellow, where hidden), and the
keypoints from label/frames.json (filled: visible, ring: hidden or outside the object's surface), one colour each.
"""
import argparse
import json
import os

import numpy as np
import open3d as o3d

COLOURS = [(230, 60, 60), (60, 120, 240), (250, 200, 0), (200, 60, 220), (0, 200, 200), (255, 140, 0)]


def read(path):
    return np.asarray(o3d.io.read_image(path))


def outline(mask):
    m = mask > 0
    inner = m.copy()
    for dy, dx in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        inner &= np.roll(np.roll(m, dy, 0), dx, 1)
    return m & ~inner


def disc(image, x, y, radius, colour, filled):
    h, w = image.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w]
    d = np.hypot(xx - x, yy - y)
    ring = (d <= radius) if filled else ((d <= radius) & (d >= radius - 1.5))
    image[ring] = colour
    image[(d <= radius + 1.2) & (d > radius) if filled else np.zeros_like(ring)] = (0, 0, 0)


def tile(scan, index, frame):
    name = "%06d.png" % index
    image = read(os.path.join(scan, "rgb", name))[:, :, :3].copy()
    full = read(os.path.join(scan, "label", "masks_full", name))
    visible = read(os.path.join(scan, "label", "masks", name))
    image[outline(full)] = (250, 220, 40)
    image[outline(visible)] = (40, 230, 60)
    for k, keypoint in enumerate(frame["keypoints"]):
        if keypoint["in_image"]:
            x, y = keypoint["pixel"]
            disc(image, x, y, 5, COLOURS[k % len(COLOURS)], keypoint.get("visible", True))
    return image


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scan")
    parser.add_argument("out")
    parser.add_argument("--frames", default="0,10,20,30")
    parser.add_argument("--crop", type=int, default=0, help="half-size of a square crop around the object (0: whole)")
    args = parser.parse_args()
    frames = json.load(open(os.path.join(args.scan, "label", "frames.json")))["frames"]
    tiles = []
    for index in [int(i) for i in args.frames.split(",")]:
        image = tile(args.scan, index, frames[index])
        if args.crop:
            x, y, w, h = frames[index]["bbox_obj"]
            cx, cy, c = x + w // 2, y + h // 2, args.crop
            cx = min(max(cx, c), image.shape[1] - c)
            cy = min(max(cy, c), image.shape[0] - c)
            image = image[cy - c:cy + c, cx - c:cx + c]
        tiles.append(image)
    sheet = np.concatenate(tiles, axis=1)
    o3d.io.write_image(args.out, o3d.geometry.Image(np.ascontiguousarray(sheet)))
    print("wrote", args.out, sheet.shape[1], "x", sheet.shape[0])


if __name__ == "__main__":
    main()
