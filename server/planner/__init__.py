"""`drilltwin plan`: many closed-loop runs of the twin over the planning options (bent angle ×
path method × controller × noise seeds), on a local process pool or a Ray cluster, ranked into a
recommended plan (a scenario to load into the twin).

Modules: `request` (the validated plan request), `runs` (one run or one floor solve, the unit of
work), `executors` (local pool, Ray), `cache` (finished runs by configuration hash), `planner`
(the two stages), `output` (plan.json, plan.csv, the recommended scenario), `plots`, `cli`.
"""
