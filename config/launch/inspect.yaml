# The inspection profile: one simulated part through the whole cell in one
# process (scanner_container): stereo_capture renders the stepped block of
# config/parts/stepped_block.stl with a 0.5 mm deep, 10 mm radius dent pressed
# into its top face, line_matcher (spacetime) → gan_refiner (the shipped model,
# rough pixels only, corrections bounded to 0.1 px) → mesh_publisher → inspector, which aligns each scan's
# points to the part's nominal CAD and publishes the verdict on
# /scanner/inspection/verdict (PASS / FAIL / UNCERTAIN, linematch_msgs/
# InspectionVerdict) and the deviation-coloured cloud on
# /scanner/inspection/deviation; reports under out/inspect/inspection/<scan_id>/,
# meshes and metrics under out/inspect/<scan_id>/, every message in
# out/inspect/scan.mcap. Run from the repository root:
#   linematch launch config/launch/inspect.yaml
# A nominal part: -p stereo_capture.defect:= (empty). Smaller and faster:
#   -p stereo_capture.scale:=0.5 (the ±0.1 mm tolerance is set for full size:
#   docs/inspect.md).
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
        - from: config/params/inspector.yaml
        - from: config/params/bag_recorder.yaml
        - { name: inspect, value: true }
        - { name: record, value: out/inspect/scan.mcap }
        - { name: stereo_capture.scans, value: 1 }
        - { name: stereo_capture.mesh, value: config/parts/stepped_block.stl }
        - { name: stereo_capture.mesh_scale, value: 0.001 }
        - { name: stereo_capture.defect, value: "dent:centre_mm=15,20,30,radius_mm=10,depth_mm=0.5" }
        - { name: stereo_capture.pose, value: "0,0,0.7,25,150,0" }
        - { name: stereo_capture.output_dir, value: out/inspect/samples }
        - { name: stereo_capture.wait_for_subscribers, value: 2 }  # line_matcher and mesh_publisher (in-process)
        - { name: stereo_capture.start_delay_s, value: 1.0 }
        - { name: stereo_capture.prerender, value: true }
        - { name: line_matcher.scans, value: 1 }
        - { name: line_matcher.method, value: spacetime }
        - { name: gan_refiner.scans, value: 1 }
        - { name: gan_refiner.model, value: models/linematchgan.onnx }
        # The inspection profile bounds each rough pixel's correction to 0.1 px:
        # unbounded, the refiner's moves on faces it never saw in training (the
        # block's riser at grazing view) made false defects on nominal parts at
        # scale 0.5, bounded none, with every true defect found at the same place
        # (docs/inspect.md, detection table). 0 = unbounded.
        - { name: gan_refiner.max_correction_px, value: 0.1 }
        - { name: mesh_publisher.scans, value: 1 }
        - { name: mesh_publisher.output_dir, value: out/inspect }
        - { name: inspector.scans, value: 1 }
        - { name: inspector.reference, value: config/parts/stepped_block.stl }
        - { name: inspector.reference_scale, value: 0.001 }
        - { name: inspector.tolerance_mm, value: 0.1 }
        - { name: inspector.output_dir, value: out/inspect/inspection }
        - { name: bag_recorder.overwrite, value: true }
