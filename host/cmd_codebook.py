"""``npulse codebook check FILE`` and ``npulse codebook optimize FILE --corpus CORPUS -o OUT.yaml``."""

from __future__ import annotations

from collections import Counter

from npulse.data import resolve
from npulse.protocol import optimize as opt
from npulse.protocol.codebook import load_codebook, parse_codebook

from .corpus import load_corpus
from .output import check_output_file, emit_json, ms


def register(sub) -> None:
    p = sub.add_parser("codebook", help="validate or optimize a codebook")
    csub = p.add_subparsers(dest="codebook_command", metavar="ACTION")
    csub.required = True
    c = csub.add_parser("check", help="validate a codebook YAML and print its fingerprint")
    c.add_argument("file")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=run_check)
    o = csub.add_parser("optimize", help="re-assign pulse counts by symbol frequency in a corpus")
    o.add_argument("file")
    o.add_argument("--corpus", required=True, help="text corpus (one message per line) or a MAVLink .tlog")
    o.add_argument("-o", "--output", required=True, metavar="OUT.yaml")
    o.add_argument("--limit", type=int, default=None, help="use at most this many corpus messages")
    o.add_argument("--json", action="store_true")
    o.set_defaults(func=run_optimize)


def run_check(args) -> int:
    cb = load_codebook(resolve("codebook", args.file))
    kinds = Counter(s.kind for s in cb.symbols)
    if args.json:
        emit_json({"file": args.file, "name": cb.name, "fingerprint": cb.fingerprint, "symbols": cb.N,
                   "kinds": dict(kinds), "modes": list(cb.modes), "valid": True})
    else:
        summary = ", ".join(f"{n} {k}" for k, n in kinds.items())
        print(f"{args.file}: ok — codebook {cb.name!r}, {cb.N} symbols ({summary}), modes {list(cb.modes)}")
        print(f"fingerprint {cb.fingerprint}")
    return 0


def run_optimize(args) -> int:
    check_output_file(args.output, "-o")
    cb = load_codebook(resolve("codebook", args.file))
    corpus = load_corpus(cb, args.corpus, args.limit)
    new = opt.optimize(cb, corpus)
    text = opt.dump_codebook(new, header=(
        f"Optimized from {args.file} (fingerprint {cb.fingerprint}) by `npulse codebook optimize`\n"
        f"corpus: {args.corpus}, {len(corpus)} messages; weights are relative symbol frequencies."))
    parse_codebook(text, args.output)  # the output must itself be a valid codebook
    with open(args.output, "w", encoding="utf-8") as fh:
        fh.write(text)
    before, after = opt.mean_message_us(cb, corpus), opt.mean_message_us(new, corpus)
    report = {"input": args.file, "corpus": args.corpus, "messages": len(corpus), "output": args.output,
              "fingerprint": new.fingerprint, "mean_message_us_before": before, "mean_message_us_after": after,
              "saving_percent": 100.0 * (before - after) / before if before else 0.0}
    if args.json:
        emit_json(report)
    else:
        print(f"wrote {args.output} (fingerprint {new.fingerprint}) from {len(corpus)} corpus messages")
        print(f"expected message time: {ms(before)} with {cb.name}, {ms(after)} optimized "
              f"({report['saving_percent']:.1f} % shorter)")
    return 0
