# A sweep spec shipped with mmtele (mmtele sweep delay-methods; docs/sweeps.md): the teleop
# scenario at five round trips, two flexible estimators, three seeds, each run 20 s.
name: delay-methods
base: teleop
set: {duration: 20 s}
zip:
  - channel.forward.delay: {from: 0 ms, to: 200 ms, num: 5}
    channel.backward.delay: {from: 0 ms, to: 200 ms, num: 5}
axes:
  estimation.flexible.method: [gauss_newton, double_stage]
seeds: 3
