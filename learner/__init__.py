"""The TD3 learner: n-step transitions, replay buffer, networks, the update, timers.

Imports ``adp`` only (never ``actors/`` or ``cluster/``). The pieces, each testable alone:
``nstep`` (episode arrays -> n-step rows), ``replay`` (torchrl memmap replay buffer and a fast
sampler), ``networks`` (twin critics; the actor lives in ``adp.policy``), ``td3`` (loss,
optimisers, ``Learner.step()`` / ``run(n)``), ``timers`` (named phase timers).
"""
