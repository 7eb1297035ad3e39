"""Side-by-side benchmarks against named peers, one module per job.

Each module ``longarm.bench.<name>`` exposes ``main(argv: list[str] | None) -> int``; the CLI
runs it as ``longarm bench <name> [options]``. Results are reported as ratios measured in one
process, never as absolute time targets.
"""
