"""A grid of video frames: one row per video, one column per time, each row labelled (e.g. healthy gaits side by
side, from ``play.py --video V.mp4 --camera side``).

    python scripts/figures/frame_strip.py OUT.jpg NAME=VIDEO.mp4 [NAME=VIDEO.mp4 ...] [--times 2.0 2.2 2.4 2.6] [--fps 50]

Each frame is scaled to ``--width`` pixels and cropped to the horizontal band ``--band TOP BOTTOM`` (shares of its
height; the sky above carries nothing); the label goes in the row's first frame.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def main(argv: list[str] | None = None) -> Path:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out")
    p.add_argument("videos", nargs="+", metavar="NAME=VIDEO")
    p.add_argument("--times", nargs="+", type=float, default=[2.0, 2.2, 2.4, 2.6], help="seconds into each video")
    p.add_argument("--fps", type=float, default=50.0, help="the videos' frame rate (play.py: the 50 Hz policy rate)")
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--band", nargs=2, type=float, default=[0.3, 0.9], metavar=("TOP", "BOTTOM"),
                   help="the rows of each frame kept, as shares of its height")
    args = p.parse_args(argv)

    import imageio.v3 as iio
    from PIL import Image, ImageDraw

    rows = []
    for spec in args.videos:
        name, path = spec.split("=", 1)
        frames = iio.imread(path)
        row = []
        for t in args.times:
            im = Image.fromarray(frames[min(round(t * args.fps), len(frames) - 1)])
            im = im.resize((args.width, round(im.height * args.width / im.width)))
            row.append(im.crop((0, round(im.height * args.band[0]), im.width, round(im.height * args.band[1]))))
        draw = ImageDraw.Draw(row[0])
        draw.rectangle(draw.textbbox((6, 6), name), fill=(0, 0, 0))
        draw.text((6, 6), name, fill=(255, 255, 255))
        rows.append(row)
    w, h = rows[0][0].size
    grid = Image.new("RGB", (w * len(args.times), h * len(rows)))
    for r, row in enumerate(rows):
        for c, im in enumerate(row):
            grid.paste(im, (c * w, r * h))
    grid.save(args.out, quality=85)
    print(f"wrote {args.out} ({len(rows)} x {len(args.times)} frames)")
    return Path(args.out)


if __name__ == "__main__":
    main()
