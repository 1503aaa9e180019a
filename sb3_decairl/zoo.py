"""rl-zoo3 hook-up: register DecPPO and DecAIRL as zoo algorithms and run the zoo's train/enjoy.

rl-zoo3 keeps its algorithms in the module dict ``rl_zoo3.ALGOS`` shared by its ``train``,
``exp_manager`` and ``enjoy`` modules; adding entries before ``train()`` parses ``--algo`` is the
documented plug-in route (as SBX does). Use::

    python -m sb3_decairl.zoo train --algo dec_ppo --env sb3_decairl/Feeding-v0 \
        --conf-file zoo_configs/dec_ppo.yml --gym-packages sb3_decairl
    python -m sb3_decairl.zoo enjoy --algo dec_ppo --env sb3_decairl/Feeding-v0 -f logs/

``--gym-packages sb3_decairl`` registers the joint envs in every (sub)process.
"""

from __future__ import annotations

import sys

ZOO_ALGOS = {"dec_ppo": "DecPPO", "dec_airl": "DecAIRL"}


def register_zoo_algos() -> None:
    """Add ``dec_ppo`` and ``dec_airl`` to rl-zoo3's algorithm table (idempotent)."""
    try:
        import rl_zoo3
        import rl_zoo3.enjoy
        import rl_zoo3.exp_manager
        import rl_zoo3.train
    except ImportError as error:  # pragma: no cover - depends on the optional extra
        missing = error.name or str(error)
        raise ImportError(
            f"the rl-zoo3 route needs the module {missing!r}, which cannot be imported ({error}); "
            "install the extra: pip install 'sb3-decairl[zoo]'",
            name=error.name,
        ) from error
    import sb3_decairl

    for key, name in ZOO_ALGOS.items():
        rl_zoo3.ALGOS[key] = getattr(sb3_decairl, name)
    for module in (rl_zoo3.train, rl_zoo3.exp_manager, rl_zoo3.enjoy):
        module.ALGOS = rl_zoo3.ALGOS


def main(argv: list[str] | None = None) -> None:
    """``python -m sb3_decairl.zoo train|enjoy [zoo arguments]``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ("train", "enjoy"):
        raise SystemExit("usage: python -m sb3_decairl.zoo {train,enjoy} [rl-zoo3 arguments]")
    register_zoo_algos()
    command, rest = argv[0], argv[1:]
    if "--gym-packages" not in rest:
        rest += ["--gym-packages", "sb3_decairl"]
    sys.argv = [f"rl_zoo3 {command}", *rest]
    if command == "train":
        from rl_zoo3.train import train

        train()
    else:
        from rl_zoo3.enjoy import enjoy

        enjoy()


if __name__ == "__main__":
    main()
