use super::*;

fn offer(fourcc: PixelFormat, exact_size: bool, fast_enough: bool) -> Offer {
    Offer {
        fourcc,
        pixels: Pixels::of(fourcc).unwrap(),
        exact_size,
        fast_enough,
    }
}

#[test]
fn jpeg_output_takes_the_devices_jpeg_and_raw_output_the_cheapest_to_convert() {
    let all = [
        offer(PixelFormat::YUYV, true, true),
        offer(PixelFormat::MJPG, true, true),
        offer(PixelFormat::RGB3, true, true),
    ];
    assert_eq!(
        choose(&all, CameraFormat::Jpeg).map(|o| o.fourcc),
        Some(PixelFormat::MJPG)
    );
    assert_eq!(
        choose(&all, CameraFormat::Raw).map(|o| o.fourcc),
        Some(PixelFormat::RGB3)
    );
    let webcam = [
        offer(PixelFormat::MJPG, true, true),
        offer(PixelFormat::YUYV, true, true),
    ];
    assert_eq!(
        choose(&webcam, CameraFormat::Raw).map(|o| o.fourcc),
        Some(PixelFormat::YUYV)
    );
    let jpeg_only = [offer(PixelFormat::JPEG, true, true)];
    assert_eq!(
        choose(&jpeg_only, CameraFormat::Raw).map(|o| o.fourcc),
        Some(PixelFormat::JPEG)
    );
    assert_eq!(choose(&[], CameraFormat::Raw), None);
}

#[test]
fn the_configured_size_comes_before_the_rate_and_the_rate_before_the_cost() {
    // A typical USB camera at 1280x720: YUYV at 10 fps, MJPEG at 30.
    let hd = [
        offer(PixelFormat::YUYV, true, false),
        offer(PixelFormat::MJPG, true, true),
    ];
    assert_eq!(
        choose(&hd, CameraFormat::Raw).map(|o| o.fourcc),
        Some(PixelFormat::MJPG)
    );
    // MJPEG only at other sizes: YUYV at the right size wins, even too slow.
    let sized = [
        offer(PixelFormat::MJPG, false, true),
        offer(PixelFormat::YUYV, true, false),
    ];
    assert_eq!(
        choose(&sized, CameraFormat::Jpeg).map(|o| o.fourcc),
        Some(PixelFormat::YUYV)
    );
}

#[test]
fn yuyv_black_white_and_the_primaries_convert_to_their_rgb() {
    // BT.601 limited range: Y' 16..235, Cb and Cr 16..240 around 128.
    let pixels = [
        ([16, 128, 128], [0, 0, 0]),
        ([235, 128, 128], [255, 255, 255]),
        ([126, 128, 128], [128, 128, 128]),
        ([81, 90, 240], [255, 0, 0]),
        ([145, 54, 34], [0, 255, 0]),
        ([41, 240, 110], [0, 0, 255]),
    ];
    for ([y, u, v], rgb) in pixels {
        let got = ycbcr_to_rgb(y, u, v);
        let close = got.iter().zip(rgb).all(|(g, want)| g.abs_diff(want) <= 1);
        assert!(close, "Y'CbCr {y} {u} {v}: {got:?}, expected {rgb:?}");
    }
    // The standard's own examples land exactly.
    assert_eq!(ycbcr_to_rgb(16, 128, 128), [0, 0, 0]);
    assert_eq!(ycbcr_to_rgb(235, 128, 128), [255, 255, 255]);
    assert_eq!(ycbcr_to_rgb(81, 90, 240), [255, 0, 0]);
    // Out of range values clamp instead of wrapping.
    assert_eq!(ycbcr_to_rgb(0, 128, 128), [0, 0, 0]);
    assert_eq!(ycbcr_to_rgb(255, 128, 128), [255, 255, 255]);
}

#[test]
fn yuyv_frames_share_chroma_per_pair_and_skip_row_padding() {
    // 2x2 pixels, rows padded to 6 bytes: row 0 black | white, row 1 red red.
    let frame = [
        16, 128, 235, 128, 0xAA, 0xAA, //
        81, 90, 81, 240, 0xAA, 0xAA,
    ];
    let mut out = vec![9; 100];
    yuyv_to_rgb8(&frame, 2, 2, 6, &mut out).unwrap();
    assert_eq!(
        out,
        [0, 0, 0, 255, 255, 255, 255, 0, 0, 255, 0, 0],
        "row 0 black and white, row 1 red"
    );
    // An odd width still reads whole pairs, and drops the pair's second pixel at the end.
    let odd = [16, 128, 235, 128, 235, 128, 16, 128];
    yuyv_to_rgb8(&odd, 3, 1, 8, &mut out).unwrap();
    assert_eq!(out, [0, 0, 0, 255, 255, 255, 255, 255, 255]);
    // A short frame is an error, not a panic.
    let e = yuyv_to_rgb8(&frame[..8], 2, 2, 6, &mut out).unwrap_err();
    assert!(e.to_string().contains("YUYV frame of 2x2"), "{e}");
}

#[test]
fn frames_become_images_of_the_configured_size() {
    let layout = |pixels, format| FrameLayout {
        pixels,
        size: [2, 1],
        stride: 4,
        resolution: [2, 1],
        format,
    };
    let mut image = Image::default();
    layout(Pixels::Yuyv, CameraFormat::Raw)
        .write_image(&[235, 128, 16, 128], &mut image)
        .unwrap();
    assert_eq!((image.width, image.height), (2, 1));
    assert_eq!(image.encoding, ImageEncoding::Rgb8);
    assert_eq!(image.data, [255, 255, 255, 0, 0, 0]);

    // RGB3 rows lose their padding; a 2x1 frame scaled to 4x2 repeats its pixels.
    let scaled = FrameLayout {
        pixels: Pixels::Rgb3,
        size: [2, 1],
        stride: 8,
        resolution: [4, 2],
        format: CameraFormat::Raw,
    };
    scaled
        .write_image(&[1, 2, 3, 4, 5, 6, 0, 0], &mut image)
        .unwrap();
    assert_eq!((image.width, image.height), (4, 2));
    assert_eq!(&image.data[..12], [1, 2, 3, 1, 2, 3, 4, 5, 6, 4, 5, 6]);

    // The device's JPEG goes out untouched when JPEG is asked for at its size, and is
    // decoded for raw output.
    let mut white = Image::new(2, 1);
    white.data.fill(255);
    let jpeg = white.encode(ImageEncoding::Jpeg, 90).unwrap().data;
    layout(Pixels::Jpeg, CameraFormat::Jpeg)
        .write_image(&jpeg, &mut image)
        .unwrap();
    assert_eq!(image.encoding, ImageEncoding::Jpeg);
    assert_eq!(image.data, jpeg);
    layout(Pixels::Jpeg, CameraFormat::Raw)
        .write_image(&jpeg, &mut image)
        .unwrap();
    assert_eq!(image.encoding, ImageEncoding::Rgb8);
    assert!(image.data.iter().all(|&b| b > 240), "{:?}", image.data);
    let broken = layout(Pixels::Jpeg, CameraFormat::Raw).write_image(&[0xFF, 0xD8, 0], &mut image);
    assert!(broken.is_err());
}

#[test]
fn the_frame_interval_asked_for_is_one_over_fps() {
    let f = frame_interval(30.0);
    assert_eq!((f.numerator(), f.denominator()), (1000, 30_000));
    let slow = frame_interval(0.001);
    assert_eq!((slow.numerator(), slow.denominator()), (1000, 1));
}

/// The error `probe` gives for `path`, checked to be a config error on `source.device`.
fn probe_error(path: &Path) -> String {
    let e = probe(path, &CameraConfig::default())
        .err()
        .unwrap_or_else(|| panic!("{} probed as a camera", path.display()));
    match e.downcast_ref::<mecha10_core::Error>() {
        Some(mecha10_core::Error::InvalidField { field, .. }) => assert_eq!(field, FIELD),
        other => panic!("not a config error on {FIELD}: {other:?} ({e:#})"),
    }
    e.to_string()
}

#[test]
fn a_missing_path_a_file_and_a_device_that_is_not_v4l2_are_config_errors_naming_the_path() {
    let missing = probe_error(Path::new("/dev/mecha10-no-such-camera"));
    assert!(
        missing.contains(
            "/dev/mecha10-no-such-camera: no such device; expected a V4L2 capture device"
        ),
        "{missing}"
    );
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("video0");
    std::fs::write(&file, "not a camera").unwrap();
    let regular = probe_error(&file);
    assert!(
        regular.contains(&format!(
            "{}: is a regular file, not a device; expected a V4L2 capture device",
            file.display()
        )),
        "{regular}"
    );
    let directory = probe_error(dir.path());
    assert!(
        directory.contains("is a directory, not a device"),
        "{directory}"
    );
    // A character device, but not a V4L2 one: VIDIOC_QUERYCAP fails.
    let null = probe_error(Path::new("/dev/null"));
    assert!(
        null.contains("/dev/null: is not a V4L2 device (it does not answer VIDIOC_QUERYCAP"),
        "{null}"
    );
    assert!(
        null.contains("expected a V4L2 capture device such as /dev/video0"),
        "{null}"
    );
}
