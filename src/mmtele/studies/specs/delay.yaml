# The delay study (mmtele study delay) as a sweep spec: every architecture on the teleop
# scenario (a hand squeezes and carries the block through the device), over the round trip,
# split evenly over both directions. The impaired link adds 5 % independent loss and a jitter
# of 20 % of the one-way delay (standard deviation) each way.
name: study-delay
base: teleop
task: delay.case
seeds: [1]
parts:
  - name: clean
    axes:
      operator_side.architecture: [mmt, dfr, wave, tdpa]
    zip:
      # round trips 0, 10, 50, 100, 200, 500, 1000 and 2000 ms
      - channel.forward.delay: [0 ms, 5 ms, 25 ms, 50 ms, 100 ms, 250 ms, 500 ms, 1000 ms]
        channel.backward.delay: [0 ms, 5 ms, 25 ms, 50 ms, 100 ms, 250 ms, 500 ms, 1000 ms]
  - name: impaired
    set: {channel.forward.loss: 0.05, channel.backward.loss: 0.05}
    axes:
      operator_side.architecture: [mmt, dfr, wave, tdpa]
    zip:
      - channel.forward.delay: [0 ms, 5 ms, 25 ms, 50 ms, 100 ms, 250 ms, 500 ms, 1000 ms]
        channel.backward.delay: [0 ms, 5 ms, 25 ms, 50 ms, 100 ms, 250 ms, 500 ms, 1000 ms]
        channel.forward.jitter: [0 ms, 1 ms, 5 ms, 10 ms, 20 ms, 50 ms, 100 ms, 200 ms]
        channel.backward.jitter: [0 ms, 1 ms, 5 ms, 10 ms, 20 ms, 50 ms, 100 ms, 200 ms]
  # the relaxing object (paper-relax's branch: 3000 N/m relaxing over 2 s) in the same loop: MMT
  # estimates it as Hunt-Crossley here, the class it does not have
  - name: relaxing
    set: {object.contact.relax: [{k: 3000 N/m, tau: 2 s}]}
    axes:
      operator_side.architecture: [mmt, dfr, wave, tdpa]
    zip:
      - channel.forward.delay: [0 ms, 50 ms, 250 ms, 500 ms]
        channel.backward.delay: [0 ms, 50 ms, 250 ms, 500 ms]
  # and MMT with the class chosen by evidence (paper-relax's estimator), beside it: the
  # difference at zero delay is the model class's
  - name: relaxing-select
    set:
      object.contact.relax: [{k: 3000 N/m, tau: 2 s}]
      estimation.flexible: {method: select, forgetting: 0.99995}
    axes:
      operator_side.architecture: [mmt]
    zip:
      - channel.forward.delay: [0 ms, 50 ms, 250 ms, 500 ms]
        channel.backward.delay: [0 ms, 50 ms, 250 ms, 500 ms]
  # a Panda holding a flexcomp block (the mujoco extra): physics mmtele did not write, on the
  # finer 3 x 3 x 3 block (the coarse one pivots on a pad's edge, docs/mujoco.md)
  - name: mujoco
    set: {robot.backend: mujoco, object.mujoco.count: 3}
    axes:
      operator_side.architecture: [mmt, dfr, wave, tdpa]
    zip:
      - channel.forward.delay: [0 ms, 50 ms, 250 ms, 500 ms]
        channel.backward.delay: [0 ms, 50 ms, 250 ms, 500 ms]
