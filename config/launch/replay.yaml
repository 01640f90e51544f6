# Replays a bag recorded from the suite (bags/*/scan.mcap, or `linematch launch
# config/launch/demo.yaml --record`) through line_matcher → gan_refiner →
# mesh_publisher: bag_player publishes the bag's capture topics (camera_info,
# /tf_static, scan events, textures, frames) with their recorded timing, and the
# three nodes compute the scan again. Run from the repository root:
#   linematch launch config/launch/replay.yaml -p bag_player.bag:=bags/gnome/scan.mcap
# (the bag's ScanEvent names its ground-truth folder relative to the repository root).
launch:
  - node:
      pkg: linematch
      exec: bag_player
      name: bag_player
      namespace: /scanner
      param:
        - from: config/params/bag_player.yaml
        - name: topics
          value: /tf_static,/scanner/left/camera_info,/scanner/right/camera_info,/scanner/projector/camera_info,/scanner/scan_events,/scanner/left/texture,/scanner/right/texture,/scanner/left/image_raw,/scanner/right/image_raw,/scanner/frame_info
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
        - { name: method, value: spacetime }
  - node:
      pkg: linematch
      exec: gan_refiner
      name: gan_refiner
      namespace: /scanner
      param:
        - from: config/params/gan_refiner.yaml
        - { name: scans, value: 1 }
        - { name: model, value: models/linematchgan.onnx }
  - node:
      pkg: linematch
      exec: mesh_publisher
      name: mesh_publisher
      namespace: /scanner
      param:
        - from: config/params/mesh_publisher.yaml
        - { name: scans, value: 1 }
        - { name: output_dir, value: out/replay }
