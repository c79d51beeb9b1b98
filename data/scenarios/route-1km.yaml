name: route-1km
description: A continuous meandering corridor of about 1000 m, textured walls, doors, posters (scale study).
seed: 53
corridor:
  start: [0, 0, 0]
  width: 2.6
  style: office
  segments:
    - {straight: 9.6}
    - {arc_deg: 26, radius: 5.2}
    - {straight: 17.9}
    - {arc_deg: -70, radius: 4.1}
    - {straight: 8.1}
    - {arc_deg: 77, radius: 3.8}
    - {straight: 13.4}
    - {arc_deg: -73, radius: 4.2}
    - {straight: 12.0}
    - {arc_deg: 87, radius: 5.0}
    - {straight: 6.2}
    - {arc_deg: -79, radius: 3.9}
    - {straight: 18.2}
    - {arc_deg: 75, radius: 5.5}
    - {straight: 17.6}
    - {arc_deg: -77, radius: 5.6}
    - {straight: 12.8}
    - {arc_deg: 70, radius: 4.9}
    - {straight: 12.0}
    - {arc_deg: -55, radius: 4.6}
    - {straight: 10.4}
    - {arc_deg: -35, radius: 5.5}
    - {straight: 17.2}
    - {arc_deg: 122, radius: 5.2}
    - {straight: 13.8}
    - {arc_deg: -33, radius: 3.8}
    - {straight: 15.5}
    - {arc_deg: -43, radius: 3.9}
    - {straight: 8.8}
    - {arc_deg: -27, radius: 4.6}
    - {straight: 14.5}
    - {arc_deg: 33, radius: 4.1}
    - {straight: 9.3}
    - {arc_deg: -41, radius: 4.4}
    - {straight: 7.0}
    - {arc_deg: 64, radius: 5.9}
    - {straight: 11.5}
    - {arc_deg: 39, radius: 3.6}
    - {straight: 8.0}
    - {arc_deg: -41, radius: 3.9}
    - {straight: 11.8}
    - {arc_deg: 32, radius: 5.7}
    - {straight: 17.2}
    - {arc_deg: -93, radius: 5.6}
    - {straight: 11.2}
    - {arc_deg: 72, radius: 3.8}
    - {straight: 19.6}
    - {arc_deg: -71, radius: 5.0}
    - {straight: 14.1}
    - {arc_deg: 53, radius: 4.4}
    - {straight: 16.2}
    - {arc_deg: -35, radius: 4.2}
    - {straight: 8.3}
    - {arc_deg: 48, radius: 3.8}
    - {straight: 9.2}
    - {arc_deg: -86, radius: 5.1}
    - {straight: 13.8}
    - {arc_deg: 66, radius: 3.6}
    - {straight: 12.2}
    - {arc_deg: -28, radius: 3.7}
    - {straight: 6.0}
    - {arc_deg: 92, radius: 3.8}
    - {straight: 10.2}
    - {arc_deg: -102, radius: 5.0}
    - {straight: 7.1}
    - {arc_deg: 28, radius: 4.4}
    - {straight: 17.7}
    - {arc_deg: -65, radius: 4.3}
    - {straight: 13.0}
    - {arc_deg: 135, radius: 4.8}
    - {straight: 12.6}
    - {arc_deg: -42, radius: 4.2}
    - {straight: 6.4}
    - {arc_deg: -24, radius: 5.8}
    - {straight: 16.3}
    - {arc_deg: -34, radius: 5.2}
    - {straight: 17.9}
    - {arc_deg: 46, radius: 4.4}
    - {straight: 9.4}
    - {arc_deg: -42, radius: 4.0}
    - {straight: 10.9}
    - {arc_deg: -35, radius: 4.5}
    - {straight: 7.2}
    - {arc_deg: 101, radius: 5.0}
    - {straight: 6.1}
    - {arc_deg: -79, radius: 4.7}
    - {straight: 13.8}
    - {arc_deg: 34, radius: 3.8}
    - {straight: 18.1}
    - {arc_deg: -45, radius: 5.6}
    - {straight: 9.1}
    - {arc_deg: 27, radius: 4.5}
    - {straight: 6.5}
    - {arc_deg: -25, radius: 4.4}
    - {straight: 12.2}
    - {arc_deg: 105, radius: 6.0}
    - {straight: 6.6}
    - {arc_deg: -48, radius: 3.8}
    - {straight: 17.3}
    - {arc_deg: -30, radius: 5.7}
    - {straight: 13.6}
    - {arc_deg: -28, radius: 3.5}
    - {straight: 9.5}
    - {arc_deg: 104, radius: 3.9}
    - {straight: 12.7}
    - {arc_deg: -69, radius: 4.4}
    - {straight: 17.2}
    - {arc_deg: -22, radius: 5.3}
    - {straight: 15.3}
    - {arc_deg: 101, radius: 4.8}
    - {straight: 18.9}
    - {arc_deg: -69, radius: 4.9}
    - {straight: 14.7}
    - {arc_deg: 56, radius: 5.7}
    - {straight: 7.6}
    - {arc_deg: -98, radius: 4.8}
    - {straight: 17.4}
    - {arc_deg: 56, radius: 4.2}
  door_every: 6
  poster_every: 5
  poster_variants: 100
  light_every: 8
teach:
  speed: 0.8
repeat:
  start_offset: [0.0, 0.1, 3]
  seed: 2
