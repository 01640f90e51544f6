# The demo profile: one simulated scan through the four nodes over DDS, written to
# out/demo/ (per scan: mesh.ply, mesh.stl, metrics.json, report.md; the scan's
# ground truth under out/demo/samples/). Run from the repository root:
#   linematch launch config/launch/demo.yaml
# Smaller: linematch launch config/launch/demo.yaml -p stereo_capture.scale:=0.25
launch:
  - node:
      pkg: linematch
      exec: stereo_capture
      name: stereo_capture
      namespace: /scanner
      param:
        - from: config/params/stereo_capture.yaml
        - { name: scans, value: 1 }
        - { name: output_dir, value: out/demo/samples }
        - { name: wait_for_subscribers, value: 2 }  # line_matcher and mesh_publisher
        - { name: start_delay_s, value: 1.0 }
  - node:
      pkg: linematch
      exec: line_matcher
      name: line_matcher
      namespace: /scanner
      param:
        - from: config/params/line_matcher.yaml
        - { name: scans, value: 1 }
  - node:
      pkg: linematch
      exec: gan_refiner
      name: gan_refiner
      namespace: /scanner
      param:
        - from: config/params/gan_refiner.yaml
        - { name: scans, value: 1 }
  - node:
      pkg: linematch
      exec: mesh_publisher
      name: mesh_publisher
      namespace: /scanner
      param:
        - from: config/params/mesh_publisher.yaml
        - { name: scans, value: 1 }
        - { name: output_dir, value: out/demo }
