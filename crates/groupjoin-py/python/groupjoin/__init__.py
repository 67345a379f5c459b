"""groupjoin: language-guided robot group joining.

Told "join the queue at the coffee stall", work out which people form that group and
where, facing which way, a robot should stand to join them. The models run in Rust
(candle, on the CPU); this package loads them once and answers numpy arrays or scene
files.

>>> import numpy as np, groupjoin
>>> pipeline = groupjoin.Pipeline()                       # the default weights
>>> queue = np.array([[4.0 - 0.8 * i, 0.0, 0.0] for i in range(4)])
>>> stall = [(4.8, -0.4), (5.4, -0.4), (5.4, 0.4), (4.8, 0.4)]
>>> goal = pipeline.join_goal(queue, "Join the queue at the coffee stall.",
...                           robot=(0.0, -3.0, 0.5), landmarks=[("coffee stall", stall)])
>>> goal.group, goal.topology
([0, 1, 2, 3], 'queue')

`Session` is the paper's online rule around the people-aware DWA planner: feed it
frames (`observe`, `track`) and ask for velocity commands (`command`).
"""

from ._groupjoin import JoinGoal, Pipeline, Session

__all__ = ["JoinGoal", "Pipeline", "Session"]
