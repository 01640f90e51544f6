#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Regression (issue 19, "an outside reader of the container got the preview
//! frames … but not the 11 MB flows nor the 22 MB cloud"): a reader that also
//! takes a full-size frame stream gets large reliable samples from another
//! participant. Its socket overflows while frames stream, so the samples arrive
//! only through RustDDS's fragment repair. RustDDS 0.15.1 repaired 8 fragments
//! of 256 B per 10 ms round and asked for at most 256 fragments per heartbeat:
//! `linematch bench products --fps 120 --frames-into-receiver` delivered 1 of 4
//! products within 30 s (the first after 19.5 s; release build, 4 MiB
//! rmem_max). The repair patch (patches/rustdds/PATCH.md) delivered 4 of 4, the
//! last after 4.5–10.3 s. This test with RustDDS's three repair files put back
//! at 0.15.1: 0 of 2 delivered, so it fails.
//!
//! The bound is the suite's own: `bag_recorder` waits `product_wait_s` (30 s)
//! for a scan's products before it reports them missing, so a product that comes
//! later is lost to the recording.

use std::process::Command;

#[test]
fn large_products_reach_a_reader_that_also_takes_a_full_size_frame_stream() {
    let domain = (20 + (std::process::id() * 7) % 190).to_string();
    let out = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args([
            "bench",
            "products",
            "--fps",
            "120",
            "--frames-into-receiver",
            "--products",
            "2",
            "--wait-s",
            "30",
            "--domain",
            &domain,
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "bench products failed");
    let delivered = |label: &str| -> (u32, u32) {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(label))
            .unwrap_or_else(|| panic!("no `{label}` line"));
        let counts = line.split(':').nth(1).unwrap().trim();
        let mut w = counts.split_whitespace();
        let got: u32 = w.next().unwrap().parse().unwrap();
        assert_eq!(w.next(), Some("of"), "{line}");
        let sent: u32 = w.next().unwrap().parse().unwrap();
        (got, sent)
    };
    assert_eq!(delivered("no frames:"), (2, 2), "without frames streaming");
    assert_eq!(
        delivered("with frames:"),
        (2, 2),
        "with frames streaming into the receiver: products lost (fragment repair)"
    );
}
