"""The route model and every route primitive, shared by the heuristics, the exact solvers'
route decoding, the dynamic policies and the learned sequencer.

A route is one robot's task list; its path runs over a node distance matrix from a start node
to an end node (for an instance, :class:`~mrta_opt.routes.kit.RouteKit` numbers the nodes:
tasks, robot starts, a zero-cost sink that open routes end at). Modules: ``distance`` (the one
leg rule, rounding included), ``kit``, ``insertion``, ``two_opt``, ``or_opt``, ``exact_order``,
``polish``, ``grow``, ``first_plan`` (a cheap first plan for the largest instances),
``held_karp``, ``validate`` (plan checks) and ``search`` (the local search, one module per
neighbourhood). Nothing is imported here, so that
:mod:`mrta_opt.instance` can use ``distance`` without an import cycle.
"""
