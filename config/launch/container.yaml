# The demo profile composed: stereo_capture, line_matcher, gan_refiner and
# mesh_publisher in one process (scanner_container), frames handed over in memory,
# the bag recorded in-process; every topic still goes out over DDS to any outside
# reader (the rerun bridge of --rerun reads the preview stream). Run from the
# repository root:
#   linematch launch config/launch/container.yaml [--rerun]
# Each hosted node takes its own section of the parameter files; -p NODE.NAME:=VALUE
# on the launch command line reaches it (e.g. -p stereo_capture.rate_hz:=60).
# Managed: write the entry as `lifecycle_node:` with `autostart: true`, and the
# launcher configures and activates each hosted node (docs/nodes.md, "Managed in
# the container"); without `autostart` they wait for `ros2 lifecycle set`.
launch:
  - node:
      pkg: linematch
      exec: scanner_container
      name: scanner_container
      namespace: /scanner
      param:
        - from: config/params/stereo_capture.yaml
        - from: config/params/line_matcher.yaml
        - from: config/params/gan_refiner.yaml
        - from: config/params/mesh_publisher.yaml
        - from: config/params/bag_recorder.yaml
        - { name: stereo_capture.scans, value: 1 }
        - { name: stereo_capture.output_dir, value: out/demo/samples }
        - { name: stereo_capture.wait_for_subscribers, value: 2 }  # line_matcher and mesh_publisher (in-process)
        - { name: stereo_capture.start_delay_s, value: 1.0 }
        - { name: stereo_capture.prerender, value: true }
        - { name: line_matcher.scans, value: 1 }
        - { name: line_matcher.method, value: spacetime }
        - { name: gan_refiner.scans, value: 1 }
        - { name: gan_refiner.model, value: models/linematchgan.onnx }
        - { name: mesh_publisher.scans, value: 1 }
        - { name: mesh_publisher.output_dir, value: out/demo }
        - { name: record, value: out/demo/scan.mcap }
        - { name: bag_recorder.overwrite, value: true }
