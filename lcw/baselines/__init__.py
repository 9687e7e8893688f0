"""Baseline controllers to compare the RHC with: the HZD controller of Grizzle, Abba & Plestan (2001)."""

from lcw.baselines.hzd import HZDController, HZDGains, HZDLaw, bhat_bernstein, build_hzd, initial_guess

__all__ = ["HZDController", "HZDGains", "HZDLaw", "bhat_bernstein", "build_hzd", "initial_guess"]
