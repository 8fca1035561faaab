# Tuning scene (tests only): a forest of 30 thin posts (radius 0.15-0.35 m, gaps >= 1 m).
name: forest
size: [16.0, 16.0]
robot: {radius: 0.2, start: [2.0, 2.0, 0.785], start_jitter: [1.0, 1.0, 1.0]}
goal: {position: [14.0, 14.0], radius: 0.5}
obstacles:
  - {type: circle, center: [9.63, 11.97], radius: 0.31}
  - {type: circle, center: [6.03, 6.00], radius: 0.32}
  - {type: circle, center: [4.05, 11.21], radius: 0.31}
  - {type: circle, center: [8.21, 6.03], radius: 0.21}
  - {type: circle, center: [5.44, 9.13], radius: 0.16}
  - {type: circle, center: [4.32, 8.15], radius: 0.24}
  - {type: circle, center: [12.25, 9.29], radius: 0.25}
  - {type: circle, center: [7.33, 3.04], radius: 0.32}
  - {type: circle, center: [10.68, 3.91], radius: 0.26}
  - {type: circle, center: [7.42, 12.79], radius: 0.27}
  - {type: circle, center: [9.45, 9.38], radius: 0.29}
  - {type: circle, center: [11.61, 12.45], radius: 0.33}
  - {type: circle, center: [9.13, 4.45], radius: 0.19}
  - {type: circle, center: [4.23, 6.72], radius: 0.16}
  - {type: circle, center: [5.11, 12.67], radius: 0.28}
  - {type: circle, center: [7.85, 8.24], radius: 0.32}
  - {type: circle, center: [12.18, 4.51], radius: 0.34}
  - {type: circle, center: [9.23, 7.27], radius: 0.33}
  - {type: circle, center: [6.26, 11.06], radius: 0.29}
  - {type: circle, center: [4.46, 5.13], radius: 0.33}
  - {type: circle, center: [4.27, 3.20], radius: 0.20}
  - {type: circle, center: [11.96, 6.75], radius: 0.29}
  - {type: circle, center: [11.59, 10.77], radius: 0.23}
  - {type: circle, center: [6.13, 7.65], radius: 0.33}
  - {type: circle, center: [10.62, 6.02], radius: 0.18}
  - {type: circle, center: [7.74, 9.92], radius: 0.32}
  - {type: circle, center: [6.28, 4.40], radius: 0.24}
  - {type: circle, center: [10.90, 8.00], radius: 0.28}
  - {type: circle, center: [8.09, 11.47], radius: 0.16}
  - {type: circle, center: [4.04, 9.64], radius: 0.16}
