"""QP backends and the solving strategies of the MPC (reference rebuild, cached structures)."""
