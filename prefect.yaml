# Prefect deployments of genetic-curriculum, for a Prefect server and a process worker:
#   prefect work-pool create gcurriculum-process --type process
#   prefect deploy --all
#   prefect worker start --pool gcurriculum-process     # in this directory, with MLFLOW_TRACKING_URI set
# Runs execute in this directory (pull step), so runs/ and the default MLflow store are here.
name: genetic-curriculum
prefect-version: 3.4.0

pull:
  - prefect.deployments.steps.set_working_directory:
      directory: "{{ $PWD }}"

deployments:
  - name: train
    description: Train one method on one benchmark from a preset (a new run each time).
    entrypoint: flows/genetic_curriculum.py:train_preset
    parameters:
      benchmark: lunar-lander
      method: gc
      preset: demo
      seed: 0
    tags: [gcurriculum, train]
    work_pool:
      name: gcurriculum-process

  - name: compare
    description: Train methods (or variants) x seeds with one preset and tabulate them.
    entrypoint: flows/compare.py:compare_methods
    parameters:
      compare:
        benchmark: lunar-lander
        methods: [gc, base]
        seeds: 3
        preset: demo
    tags: [gcurriculum, compare]
    work_pool:
      name: gcurriculum-process

  - name: retrain
    description: >-
      Nightly re-training: warm-start a challenger from the champion, train 2 epochs, promote
      it only through the McNemar gate. At most one at a time; a run scheduled while one is
      still going waits for it (collision strategy ENQUEUE).
    entrypoint: flows/retrain.py:retrain
    parameters:
      request:
        benchmark: lunar-lander
        method: gc
        preset: demo
        epochs: 2
    tags: [gcurriculum, retrain]
    concurrency_limit:
      limit: 1
      collision_strategy: ENQUEUE
    schedules:
      - cron: "0 3 * * *"
        timezone: Europe/Berlin
        active: true
    work_pool:
      name: gcurriculum-process
