"""Planning: parameters, cart-table model, crawl gait and phases, the QP, its solvers, the MPC loop.

Core dependencies only (numpy, scipy, qpsolvers, daqp). Data flow: params -> cart_table -> gait ->
phase -> qp -> solve -> plan -> mpc; baselines/ holds the fixed-footstep and NLP planners.
"""
