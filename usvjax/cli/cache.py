"""``usvjax cache info | clear``: the persistent compilation cache
(:mod:`usvjax.backend.cache`)."""

from __future__ import annotations

__all__ = ["cache_command"]


def cache_command(args, parser) -> int:
    from usvjax.backend.cache import cache_info, clear_cache
    from usvjax.experiments.runfiles import dumps

    if args.stale and args.action != "clear":
        parser.error("--stale goes with clear")
    if args.action == "clear":
        removed = clear_cache(stale_only=args.stale)
        result = {"removed": removed} | cache_info()
    else:
        result = cache_info()
    if args.json:
        print(dumps(result))
        return 0
    where = result["folder"] or "off (USVJAX_CACHE_DIR is empty)"
    if args.action == "clear":
        print(f"removed {result['removed']} entries")
    print(f"compilation cache: {where}")
    for tag, v in result["versions"].items():
        mark = "  (stale: another jax/jaxlib, never read)" if v["stale"] else ""
        print(f"  {tag}: {v['entries']} entries, {v['bytes'] / 2**20:.1f} MiB{mark}")
    return 0
