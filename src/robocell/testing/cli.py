"""CLI: `robocell generate-station` (generated stations and the corpus, robocell.testing)."""
from __future__ import annotations

from pathlib import Path


def register(commands) -> None:
    p = commands.add_parser(
        "generate-station",
        help="write a generated (seeded) welding station, or stations of the corpus, as YAML")
    p.add_argument("--robots", type=int, default=None, metavar="N", help="robots, 2-10")
    p.add_argument("--tasks", type=int, default=None, metavar="M", help="tasks, 1-400")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument("--corpus", metavar="NAME", default=None,
                   help="a corpus entry instead of --robots/--tasks/--seed (see --list)")
    p.add_argument("--corpus-dir", metavar="DIR", default=None,
                   help="write every corpus station to DIR/NAME.yaml")
    p.add_argument("--list", action="store_true", help="list the corpus entries")
    p.add_argument("--out", metavar="FILE", default=None, help="output YAML file")
    p.set_defaults(func=cmd_generate)


def cmd_generate(args) -> int:
    from robocell.errors import StationError
    from robocell.testing.corpus import CORPUS, corpus_station
    from robocell.testing.stations import generate_station, validate_document, write_station

    if args.list:
        for name, n, m, seed in CORPUS:
            print(f"{name:<10} robots {n:>2}  tasks {m:>3}  seed {seed}")
        return 0
    if args.corpus_dir is not None:
        out = Path(args.corpus_dir)
        if not out.is_dir():
            raise StationError("output directory does not exist", key="--corpus-dir",
                               value=str(out), fix="create the directory first")
        for name, n, m, seed in CORPUS:
            doc = corpus_station(name)
            validate_document(doc, file=name)
            write_station(doc, out / f"{name}.yaml", header=_header(n, m, seed, name))
        print(f"wrote {len(CORPUS)} stations to {out}")
        return 0
    if args.out is None:
        raise StationError("no output file", key="--out", fix="give --out FILE.yaml")
    out = Path(args.out)
    if not out.parent.is_dir():
        raise StationError("output directory does not exist", key="--out", value=str(out),
                           fix="create the directory first or give another path")
    if args.corpus is not None:
        doc = corpus_station(args.corpus)
        entry = next(e for e in CORPUS if e[0] == args.corpus)
        header = _header(entry[1], entry[2], entry[3], args.corpus)
    else:
        if args.robots is None or args.tasks is None:
            raise StationError("missing --robots or --tasks", key="--robots/--tasks",
                               fix="give --robots N --tasks M (or --corpus NAME)")
        doc = generate_station(args.robots, args.tasks, args.seed)
        header = _header(args.robots, args.tasks, args.seed)
    st = validate_document(doc, file=str(out))
    write_station(doc, out, header=header)
    print(f"wrote {out}: {len(st.robots)} robots, {len(st.tasks)} tasks, "
          f"{len(st.environment)} environment shapes, {len(st.precedences)} precedences")
    return 0


def _header(n, m, seed, corpus=None) -> str:
    src = f"--corpus {corpus}" if corpus else f"--robots {n} --tasks {m} --seed {seed}"
    return (f"generated station (robocell generate-station {src}); reproducible from the seed; "
            "see docs/station.md")
