"""The squeeze scene of the CTU haptic study: Squeeze-v0 and what it is built from.

Apart from the hand-over core (it shares no module with it and has its own env-code digest):

- :mod:`~handover_gym.envs.squeeze.squeeze_v0`: the ``handover_gym/Squeeze-v0`` env (one env
  version per file; registered in :mod:`handover_gym.envs`);
- :mod:`~handover_gym.envs.squeeze.model`: the deformation models and :func:`simulate_squeeze`
  (MJCF templates in ``assets/``);
- :mod:`~handover_gym.envs.squeeze.objects`: the study's objects and foams (tables in
  ``data/ctu-squeeze/``);
- :mod:`~handover_gym.envs.squeeze.grippers`: the study's four hands;
- :mod:`~handover_gym.envs.squeeze.render`: the env's ``rgb_array`` picture;
- :mod:`~handover_gym.envs.squeeze.provenance`: the squeeze env's code digest.
"""
