use std::time::Duration;

use mecha10_core::messages::{topics, Image, ImageEncoding};
use mecha10_core::messaging::{Bus, Envelope, QueueOptions};
use mecha10_core::{Clock, Context, NodeImpl};

use super::*;

/// The camera on a simulated clock, and a subscriber to its frames.
async fn rig(
    config: CameraConfig,
    root: &Path,
) -> (Clock, mecha10_core::Receiver<serde_json::Value>) {
    let bus = Bus::in_process();
    let clock = Clock::simulated();
    let viewer = Context::builder("viewer")
        .bus(bus.clone())
        .build()
        .await
        .unwrap();
    let frames = viewer
        .subscribe_with(topics::CAMERA_RGB, QueueOptions { capacity: 256 })
        .await
        .unwrap();
    let ctx = Context::builder("camera")
        .bus(bus)
        .clock(clock.clone())
        .topics(Camera::default_topics())
        .build()
        .await
        .unwrap();
    let camera = Camera::load(config, root).unwrap();
    tokio::spawn(async move {
        // The viewer context must outlive the test's receiving.
        let _viewer = viewer;
        camera.run(ctx).await
    });
    (clock, frames)
}

async fn next(frames: &mut mecha10_core::Receiver<serde_json::Value>) -> Image {
    let envelope: Envelope = tokio::time::timeout(Duration::from_secs(10), frames.recv_envelope())
        .await
        .expect("a frame came")
        .expect("open");
    Image::from_bytes(&envelope.payload.bytes()).expect("an M10I frame")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn frames_arrive_at_the_configured_fps_stamped_with_the_clock() {
    let config = CameraConfig {
        fps: Hz::literal(20.0),
        resolution: [16, 8],
        ..CameraConfig::default()
    };
    let (clock, mut frames) = rig(config, Path::new(".")).await;
    // 5 s at 20 fps: frames at 0, 0.05, ..., 5.0 s, one per step of the clock.
    for n in 0..=100u64 {
        if n > 0 {
            clock.advance(Duration::from_millis(50));
        }
        let frame = next(&mut frames).await;
        assert_eq!(frame.timestamp_ns, n * 50_000_000, "frame {n}");
        assert_eq!(
            (frame.width, frame.height, frame.encoding),
            (16, 8, ImageEncoding::Rgb8)
        );
    }
    assert!(frames.try_recv().is_none(), "no frame before its time");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn jpeg_frames_decode_at_the_configured_size_as_the_vision_nodes_read_them() {
    let config = CameraConfig {
        format: CameraFormat::Jpeg,
        resolution: [64, 48],
        ..CameraConfig::default()
    };
    let (_clock, mut frames) = rig(config, Path::new(".")).await;
    let frame = next(&mut frames).await;
    assert_eq!(frame.encoding, ImageEncoding::Jpeg);
    let rgb = frame.to_rgb8().expect("decodes");
    assert_eq!(
        (rgb.width, rgb.height, rgb.data.len()),
        (64, 48, 64 * 48 * 3)
    );
    // The first bar is white, the last black.
    let [r, g, b] = rgb.pixel(1, 24).unwrap();
    assert!(r > 200 && g > 200 && b > 200, "{r} {g} {b}");
    let [r, g, b] = rgb.pixel(62, 24).unwrap();
    assert!(r < 50 && g < 50 && b < 50, "{r} {g} {b}");
}

fn solid(width: u32, height: u32, rgb: [u8; 3]) -> Vec<u8> {
    let mut image = Image::new(width, height);
    for p in image.data.chunks_mut(3) {
        p.copy_from_slice(&rgb);
    }
    image.encode(ImageEncoding::Png, 0).unwrap().data
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_directory_plays_in_name_order_scaled_and_looped() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("shots")).unwrap();
    std::fs::write(dir.path().join("shots/b.png"), solid(10, 10, [0, 0, 255])).unwrap();
    std::fs::write(dir.path().join("shots/a.png"), solid(4, 2, [255, 0, 0])).unwrap();
    std::fs::write(dir.path().join("shots/notes.txt"), "not an image").unwrap();
    let config = CameraConfig {
        source: CameraSource::Directory("shots".into()),
        resolution: [8, 6],
        ..CameraConfig::default()
    };
    let (clock, mut frames) = rig(config, dir.path()).await;
    let mut colours = Vec::new();
    for n in 0..4 {
        if n > 0 {
            clock.advance(Duration::from_millis(100));
        }
        let frame = next(&mut frames).await;
        assert_eq!((frame.width, frame.height), (8, 6));
        colours.push(frame.pixel(7, 5).unwrap());
    }
    assert_eq!(
        colours,
        [[255, 0, 0], [0, 0, 255], [255, 0, 0], [0, 0, 255]]
    );
}

#[test]
fn an_empty_or_missing_directory_and_a_device_are_config_errors() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("empty")).unwrap();
    let with = |source: CameraSource| CameraConfig {
        source,
        ..CameraConfig::default()
    };
    let message = |e: anyhow::Error| {
        assert!(
            mecha10_core::config_error(&e).is_some()
                || e.downcast_ref::<mecha10_core::Error>().is_some(),
            "{e:#}"
        );
        format!("{e:#}")
    };
    let empty =
        Camera::load(with(CameraSource::Directory("empty".into())), dir.path()).unwrap_err();
    assert!(message(empty).contains("empty: no .png, .jpg or .jpeg files to play"));
    let missing =
        Camera::load(with(CameraSource::Directory("gone".into())), dir.path()).unwrap_err();
    assert!(message(missing).contains("gone: cannot be read"));
    let device = Camera::load(
        with(CameraSource::Device("/dev/mecha10-no-such-camera".into())),
        dir.path(),
    )
    .unwrap_err();
    let device = message(device);
    if cfg!(feature = "v4l2") {
        assert!(
            device.contains("/dev/mecha10-no-such-camera: no such device"),
            "{device}"
        );
    } else {
        assert!(
            device.contains("/dev/mecha10-no-such-camera: this build has no V4L2 support")
                && device.contains("--features v4l2"),
            "{device}"
        );
    }
    let tiny = CameraConfig {
        resolution: [0, 10],
        ..CameraConfig::default()
    };
    assert!(message(Camera::load(tiny, dir.path()).unwrap_err()).contains("resolution"));
}

#[test]
fn the_config_file_reads_the_documented_forms() {
    let config: CameraConfig = serde_json::from_value(serde_json::json!({
        "source": { "directory": "captures" },
        "fps": 15,
        "resolution": [640, 480],
        "format": "jpeg"
    }))
    .unwrap();
    assert_eq!(config.source, CameraSource::Directory("captures".into()));
    assert_eq!(config.format, CameraFormat::Jpeg);
    let pattern: CameraConfig =
        serde_json::from_value(serde_json::json!({ "source": "test_pattern" })).unwrap();
    assert_eq!(pattern.source, CameraSource::TestPattern);
}

fn resolved(text: &str, environment: Environment) -> mecha10_core::config::ResolvedConfig {
    let file = "configs/nodes/@mecha10/camera/config.json";
    mecha10_core::config::ResolvedConfig {
        file: file.into(),
        document: std::sync::Arc::new(mecha10_jsonc::Document::parse(file, text).unwrap()),
        section: mecha10_jsonc::JsonPath::root().key(environment.as_str()),
        environment,
    }
}

#[test]
fn the_build_check_opens_the_device_of_this_machines_environment_only() {
    let check = crate::framework_node("camera").unwrap().check_config;
    let here = Environment::from_env().unwrap_or_default();
    let there = match here {
        Environment::Dev => Environment::Production,
        _ => Environment::Dev,
    };
    // The camera in `env`, the test pattern in the other environment.
    let text = |env: Environment| {
        let other = if env == here { there } else { here };
        format!(
            "{{\"{}\": {{}},\n \"{}\": {{\"source\": {{\"device\": \"/dev/mecha10-no-such-camera\"}}}}}}",
            other.as_str(),
            env.as_str()
        )
    };
    let config = resolved(&text(here), here);
    let error = check(Path::new("."), here, Some(&config))
        .unwrap_err()
        .to_string();
    let at = format!(
        "configs/nodes/@mecha10/camera/config.json:2:{}: {}.source.device: /dev/mecha10-no-such-camera: ",
        here.as_str().len() + 28,
        here.as_str()
    );
    let why = match cfg!(feature = "v4l2") {
        true => "no such device",
        false => "this build has no V4L2 support",
    };
    assert!(error.starts_with(&format!("{at}{why}")), "{error}");
    // The other environment's camera is on another machine (a robot this laptop builds for).
    let elsewhere = resolved(&text(there), there);
    let checked = check(Path::new("."), there, Some(&elsewhere));
    assert_eq!(checked.is_ok(), cfg!(feature = "v4l2"), "{checked:?}");
}
