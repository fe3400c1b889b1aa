"""``python -m f1ope.io`` / ``f1ope-import``: import real-car logs, export datasets.

    f1ope-import rosbag2 BAG... --config import.yaml --map MAP --out DIR [--overwrite]
    f1ope-import zarr DIR_OR_ZIP --out DIR [--map MAP] [--overwrite]
    f1ope-import export DATASET.h5 --format rosbag2|minari --out DIR [--storage sqlite3|mcap]
                 [--reward progress] [--id f1ope/NAME-v0] [--overwrite]

Exit status (as f1ope_cli): 0 success, 2 usage or configuration error, 3 bad input file or output;
the message with the error id goes to stderr.
"""
from __future__ import annotations

import argparse
import sys

from .errors import ConfigFormatError, IoFormatError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="f1ope-import", description="Import real-car logs into f1ope datasets; "
                                "export f1ope datasets to ROS 2 bags and Minari.")
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("rosbag2", help="ROS 2 bags (sqlite3 or MCAP) -> DIR/<split>.h5")
    b.add_argument("bags", nargs="+", metavar="BAG")
    b.add_argument("--config", help="import.yaml (topics, episodes, agent; F1TENTH defaults)")
    b.add_argument("--map", required=True, help="map YAML of the track (rewards, start points)")
    b.add_argument("--out", required=True)
    b.add_argument("--overwrite", action="store_true")
    z = sub.add_parser("zarr", help="the thesis's zarr dataset -> DIR/train.h5, DIR/eval.h5")
    z.add_argument("archive", metavar="DIR_OR_ZIP")
    z.add_argument("--out", required=True)
    z.add_argument("--map", help="recompute the rewards with f1ope's conventions on this map")
    z.add_argument("--overwrite", action="store_true")
    e = sub.add_parser("export", help="f1ope dataset -> rosbag2 or Minari")
    e.add_argument("dataset", metavar="DATASET.h5")
    e.add_argument("--format", required=True, choices=["rosbag2", "minari"])
    e.add_argument("--out", required=True, help="bag directory (rosbag2) / Minari datasets root (minari)")
    e.add_argument("--storage", default="sqlite3", choices=["sqlite3", "mcap"])
    e.add_argument("--reward", default="progress")
    e.add_argument("--id", help="Minari dataset id (default f1ope/<file stem>-v0)")
    e.add_argument("--overwrite", action="store_true")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "rosbag2":
            from .rosbag_import import import_rosbag2
            out = import_rosbag2(args.bags, args.config, args.map, args.out, args.overwrite)
            print("wrote " + ", ".join(out.values()))
        elif args.command == "zarr":
            from .zarr_import import import_thesis_zarr
            out = import_thesis_zarr(args.archive, args.out, args.map, args.overwrite)
            print("wrote " + ", ".join(out.values()))
        elif args.format == "rosbag2":
            from .rosbag_export import export_rosbag2
            print("wrote " + export_rosbag2(args.dataset, args.out, args.storage, args.overwrite))
        else:
            from .minari_export import export_minari
            i = export_minari(args.dataset, args.out, args.id, args.reward, args.overwrite)
            print(f"wrote Minari dataset {i} under {args.out} (load with MINARI_DATASETS_PATH={args.out})")
    except IoFormatError as err:
        print(f"f1ope-import: error: {err}", file=sys.stderr)
        return 2 if isinstance(err, ConfigFormatError) else 3
    return 0


if __name__ == "__main__":
    sys.exit(main())
