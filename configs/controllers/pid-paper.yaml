description: >-
  Classical PID (derivative on measured yaw rate, on the rate error on a turning course reference;
  conditional-integration anti-windup, 35 deg limit), gains fitted by tools/fit_pid_paper.py so that its ITAE
  matches the paper's PID rows (5345 weak, 6788 strong).
kind: pid
params:
  kp: 0.7939   # fitted: weak ITAE 5351.7 (paper 5345, +0.1%), strong 6792.3 (paper 6788, +0.1%)
  ki: 0.02202
  kd: 7.28
