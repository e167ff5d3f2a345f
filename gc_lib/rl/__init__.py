"""Reinforcement learning on scenarios: the training backends and agents (`backends`,
`sbx_agents`, `agents`), policies as batch functions (`policies`), batched rollouts
(`rollout`), scenario sampling and schedules (`scenarios`, `schedules`), one epoch of training
(`training`), evaluation (`evaluation`), replay (`replay`), and what every method is asked to
do each epoch (`interface`)."""
