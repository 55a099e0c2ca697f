//! `ridgesim render`: PNG and SVG pictures of a relaxed ridge, with and without mirror images.

mod common;
use common::ridgesim;

use std::path::Path;
use std::process::Output;

fn ok(out: &Output) {
    assert!(out.status.success(), "stdout {}\nstderr {}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
}

/// Decode the PNG, check its size and that it is not one colour.
fn check_png(path: &Path, width: u32, height: u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png).unwrap().to_rgb8();
    assert_eq!((img.width(), img.height()), (width, height));
    let first = *img.get_pixel(0, 0);
    let differing = img.pixels().filter(|p| **p != first).count();
    assert!(differing > (width * height / 10) as usize, "only {differing} pixels differ from the corner's");
    let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(colours.len() > 20, "{} colours", colours.len());
}

#[test]
fn renders_png_and_svg_with_and_without_mirrors() {
    let dir = std::env::temp_dir().join(format!("ridgesim-render-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = dir.to_str().unwrap().to_string();
    ok(&ridgesim(&["relax", "--resolution", "1", "--lambda", "1e-2", "--out", &run]));
    let state = dir.join("sheet.vtu");
    let state = state.to_str().unwrap();
    let mut sizes = vec![];
    for mirror in [false, true] {
        let tag = if mirror { "mirror" } else { "plain" };
        let png = dir.join(format!("{tag}.png"));
        let svg = dir.join(format!("{tag}.svg"));
        for (file, w, h) in [(&png, "320", "200"), (&svg, "300", "300")] {
            let mut args =
                vec!["render", state, "--out", file.to_str().unwrap(), "--field", "bending_density", "--log", "--width", w, "--height", h];
            if mirror {
                args.push("--mirror");
            }
            ok(&ridgesim(&args));
            assert!(file.exists());
        }
        check_png(&png, 320, 200);
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg") && text.contains("<polygon"), "not an SVG with polygons");
        sizes.push(text.matches("<polygon").count());
    }
    // The mirror images are the sheet four more times.
    assert_eq!(sizes[1], 5 * sizes[0]);

    // --view X,Y,Z as the help and README write it (with a negative component), the state after it.
    let top = dir.join("top.png");
    ok(&ridgesim(&["render", "--view", "0,0,-1", "--out", top.to_str().unwrap(), "--width", "128", "--height", "128", state]));
    assert!(top.exists());
    let out = ridgesim(&["render", state, "--view", "0,1", "--out", dir.join("v.png").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("view"));

    // Bad input exits 2 before drawing, naming the option.
    let bad = dir.join("bad.png");
    let out = ridgesim(&["render", state, "--out", bad.to_str().unwrap(), "--field", "nope"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--field") && err.contains("bending_density"), "{err}");
    assert!(!bad.exists());
    for args in [
        vec!["--out", dir.join("x.jpg").to_str().unwrap()].into_iter().map(String::from).collect::<Vec<_>>(),
        vec!["--out".into(), bad.to_str().unwrap().into(), "--width".into(), "10".into()],
    ] {
        let mut all = vec!["render".to_string(), state.to_string()];
        all.extend(args);
        let all: Vec<&str> = all.iter().map(String::as_str).collect();
        assert_eq!(ridgesim(&all).status.code(), Some(2), "{all:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
