# A cluttered field: 28 small circles, boxes and triangles scattered (seeded, then frozen
# here) between the start and the goal, with gaps of at least about 0.9 m between them.
name: cluttered
size: [20.0, 20.0]
robot:
  radius: 0.2
  start: [2.0, 2.0, 0.785]
  start_jitter: [1.0, 1.0, 0.5]
goal: {position: [18.0, 18.0], radius: 0.5}
obstacles:
  - {type: circle, center: [12.06, 16.01], radius: 0.79}
  - {type: box, center: [6.27, 7.35], size: [1.46, 0.51], angle: 0.96}
  - {type: polygon, points: [[14.45, 10.4], [14.09, 9.39], [15.14, 9.58]]}
  - {type: circle, center: [5.32, 11.88], radius: 0.42}
  - {type: box, center: [3.52, 10.47], size: [1.01, 1.51], angle: 0.39}
  - {type: polygon, points: [[11.05, 10.24], [10.11, 10.7], [10.19, 9.66]]}
  - {type: circle, center: [8.36, 3.05], radius: 0.82}
  - {type: box, center: [9.38, 6.47], size: [0.94, 0.61], angle: 1.4}
  - {type: polygon, points: [[13.39, 4.63], [12.45, 5.73], [11.96, 4.37]]}
  - {type: circle, center: [16.11, 11.26], radius: 0.47}
  - {type: box, center: [5.79, 16.45], size: [1.11, 0.7], angle: 1.15}
  - {type: polygon, points: [[7.51, 12.17], [7.7, 10.84], [8.76, 11.67]]}
  - {type: circle, center: [13.92, 14.75], radius: 0.47}
  - {type: box, center: [9.07, 14.82], size: [0.52, 1.19], angle: 0.88}
  - {type: polygon, points: [[11.89, 7.75], [11.18, 8.52], [10.86, 7.52]]}
  - {type: circle, center: [9.44, 17.22], radius: 0.66}
  - {type: box, center: [13.4, 12.13], size: [1.57, 0.87], angle: -0.31}
  - {type: polygon, points: [[6.44, 3.44], [5.94, 4.33], [5.43, 3.45]]}
  - {type: circle, center: [15.18, 4.63], radius: 0.7}
  - {type: box, center: [16.24, 14.63], size: [1.47, 1.08], angle: 1.25}
  - {type: polygon, points: [[3.52, 7.22], [2.7, 6.59], [3.65, 6.19]]}
  - {type: circle, center: [14.62, 16.92], radius: 0.83}
  - {type: box, center: [16.7, 8.5], size: [0.78, 1.0], angle: 0.47}
  - {type: polygon, points: [[3.96, 14.61], [3.69, 13.37], [4.9, 13.76]]}
  - {type: circle, center: [14.65, 7.09], radius: 0.8}
  - {type: box, center: [10.9, 13.64], size: [0.94, 0.8], angle: -0.38}
  - {type: polygon, points: [[10.83, 4.37], [10.08, 4.86], [10.02, 3.97]]}
  - {type: circle, center: [17.37, 3.42], radius: 0.55}
