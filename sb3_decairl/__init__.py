"""sb3-decairl: decentralized adversarial inverse reinforcement learning (Dec-AIRL) for Stable-Baselines3."""

# first: when this process is the command line, Ctrl-C or SIGTERM while the package loads ends it with one line
from sb3_decairl.common.signals import install_start_up_handlers as _install_start_up_handlers

_install_start_up_handlers()

from sb3_decairl import envs as _envs  # noqa: F401  (registers the gymnasium ids)
from sb3_decairl import registry as _registry  # noqa: F401  (hands common/ the file schemas and the class table)
from sb3_decairl.version import __version__

__all__ = ["DecAIRL", "DecPPO", "__version__"]


def __getattr__(name: str):
    # Lazy imports keep `import sb3_decairl` light (the envs register without loading torch models).
    if name == "DecPPO":
        from sb3_decairl.dec_ppo import DecPPO

        return DecPPO
    if name == "DecAIRL":
        from sb3_decairl.dec_airl import DecAIRL

        return DecAIRL
    raise AttributeError(f"module 'sb3_decairl' has no attribute {name!r}")
