# Three satellites on a ring with every kind of network fault and an actuator fault: the
# network FMU must rebuild the same faulty network block as swarm-run (same seed).
name: trio-faults
satellites:
  - name: sat1
    J0: [[10, 0, 4], [0, 15, 0], [4, 0, 20]]
    sigma0: [0.2, 0.2, -0.2]
    omega0: [0.05, -0.03, 0.07]
  - name: sat2
    J0: [[12, 1, 0.5], [1, 14, 3], [0.5, 3, 22]]
    sigma0: [0.3, 0.2, 0.3]
    omega0: [0.02, -0.06, 0.03]
  - name: sat3
    J0: [[15, 0.8, 2], [0.8, 19, 1], [2, 1, 21]]
    sigma0: [-0.2, 0.1, -0.1]
    omega0: [-0.026, 0.022, -0.013]
controller: {a: 0.6, b: 0.8, alpha: 5/7, d0: 0.02, u_max: 1.0}
reference:
  sigma0: [-0.5, -0.4, 0.3]
  omega: {amplitude: [0.1, 0.1, -0.1], period: [40, 50, 60], phase: [0, pi/2, 0]}
network:
  link_defaults: {k_i: 6, k_j: 4, k_s: 0.04}
  links:
    - {from: sat2, to: sat1, delay: 0.1 + 0.05*sin(t)}
    - {from: sat3, to: sat2, delay: 0}
    - {from: sat1, to: sat3, delay: 0.25}
    - {from: sat1, to: sat2, delay: 0.15}
faults:
  packet_loss: [{from: sat2, to: sat1, probability: 0.3}]
  jitter: [{from: sat1, to: sat3, amplitude: 0.02}]
  dropouts: [{from: sat3, to: sat2, start: 0.5, end: 0.9}]
  silent: [{satellite: sat1, start: 1.2, hold: last}]
  actuators: [{satellite: sat2, bias_B: [0.01, 0, -0.02]}]
simulation: {t_end: 2, h: 0.01, seed: 7}
