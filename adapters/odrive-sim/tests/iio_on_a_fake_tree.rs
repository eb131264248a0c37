//! The adapter's IMU readers on the fake IIO tree the simulator serves,
//! laid out as the kernel's: sysfs reads with calibration and axis map,
//! the buffered interface's scans, and set-up errors that name the file.

use balbot_odrive::iio::{AxisMap, IioConfig, IioImu, ImuSample, ImuSource};
use balbot_odrive::iio_buffer::{BufferConfig, IioBufferImu, STALE_SCAN_NS};
use balbot_odrive_sim::iio::FakeIio;
#[test]
fn a_device_is_found_by_name_and_read_with_its_calibration_and_axis_map() {
    let dir = tempfile::tempdir().unwrap();
    let fake = FakeIio::create(dir.path(), "bmi088").unwrap();
    std::fs::create_dir(dir.path().join("iio:device1")).unwrap();
    std::fs::write(dir.path().join("iio:device1/name"), "other\n").unwrap();
    // A per-axis offset on z, as some drivers have.
    std::fs::write(fake.dir().join("in_accel_z_offset"), "10\n").unwrap();
    fake.write(&ImuSample { gyro_pitch_rad_s: 0.5, accel_forward_m_s2: -1.0, accel_up_m_s2: 9.81 }).unwrap();
    let cfg = IioConfig {
        device: "bmi088".into(),
        root: dir.path().into(),
        axes: AxisMap { pitch_gyro: "-y".into(), ..AxisMap::default() },
        buffer: None,
    };
    let mut imu = IioImu::open(&cfg).unwrap();
    let s = imu.read().unwrap();
    let (gyro_lsb, accel_lsb) = (balbot_odrive_sim::iio::GYRO_SCALE, balbot_odrive_sim::iio::ACCEL_SCALE);
    assert!((s.gyro_pitch_rad_s + 0.5).abs() <= gyro_lsb, "the sign of -y: {s:?}");
    assert!((s.accel_forward_m_s2 + 1.0).abs() <= accel_lsb, "{s:?}");
    assert!((s.accel_up_m_s2 - (9.81 + 10.0 * accel_lsb)).abs() <= accel_lsb, "the offset: {s:?}");
    fake.write(&ImuSample { gyro_pitch_rad_s: -0.25, ..ImuSample::default() }).unwrap();
    assert!((imu.read().unwrap().gyro_pitch_rad_s - 0.25).abs() <= gyro_lsb, "read anew each time");

    let missing = IioImu::open(&IioConfig { device: "mpu6050".into(), ..cfg.clone() }).unwrap_err().to_string();
    assert!(missing.contains("mpu6050") && missing.contains("bmi088") && missing.contains("other"), "{missing}");
    let axis = IioImu::open(&IioConfig { axes: AxisMap { up_accel: "w".into(), ..AxisMap::default() }, ..cfg })
        .unwrap_err()
        .to_string();
    assert!(axis.contains("`w`"), "{axis}");
}

/// The buffered interface end to end on the fake tree: the adapter
/// enables its three channels (and only those: the scan is 6 bytes),
/// takes the newest of the scans waiting, says when scans stop, and
/// disables the buffer when it goes.
#[test]
fn scans_are_read_newest_first_and_a_stopped_imu_is_named() {
    use balbot_odrive_sim::iio::{ACCEL_SCALE, GYRO_SCALE};
    let dir = tempfile::tempdir().unwrap();
    let dev = dir.path().join("dev");
    let fake = FakeIio::create(&dir.path().join("sys"), "mpu6050").unwrap().with_buffer(&dev).unwrap();
    let cfg = IioConfig {
        device: "mpu6050".into(),
        root: dir.path().join("sys"),
        axes: AxisMap { pitch_gyro: "-y".into(), ..AxisMap::default() },
        buffer: Some(BufferConfig { dev_root: dev.clone(), trigger: Some("mpu6050-dev0".into()), length: 16 }),
    };
    // The fake samples on its own clock: a writer thread, as a trigger.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (flag, fake) = (std::sync::Arc::clone(&stop), std::sync::Arc::new(std::sync::Mutex::new(fake)));
    let writer = {
        let fake = std::sync::Arc::clone(&fake);
        std::thread::spawn(move || {
            let mut k = 0.0;
            while !flag.load(std::sync::atomic::Ordering::Relaxed) {
                k += 1.0;
                let s = ImuSample { gyro_pitch_rad_s: 0.5, accel_forward_m_s2: -1.0, accel_up_m_s2: 9.0 + k * 1e-3 };
                fake.lock().unwrap().write(&s).unwrap();
                std::thread::sleep(std::time::Duration::from_micros(500));
            }
        })
    };
    let mut imu = IioBufferImu::open(&cfg, cfg.buffer.as_ref().unwrap()).unwrap();
    let sys = dir.path().join("sys/iio:device0");
    assert_eq!(std::fs::read_to_string(sys.join("trigger/current_trigger")).unwrap(), "mpu6050-dev0");
    assert_eq!(std::fs::read_to_string(sys.join("buffer/length")).unwrap(), "16");
    assert_eq!(imu.scan_size(), 6, "three s16 channels, nothing else enabled");
    std::thread::sleep(std::time::Duration::from_millis(20));
    let first = imu.read().unwrap();
    assert!((first.gyro_pitch_rad_s + 0.5).abs() <= GYRO_SCALE, "the sign of -y: {first:?}");
    assert!((first.accel_forward_m_s2 + 1.0).abs() <= ACCEL_SCALE, "{first:?}");
    std::thread::sleep(std::time::Duration::from_millis(20));
    let later = imu.read().unwrap();
    assert!(later.accel_up_m_s2 > first.accel_up_m_s2 + 0.005, "the newest scan: {first:?} then {later:?}");
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    writer.join().unwrap();
    // The writer's last scans, taken: from here on none comes.
    let _ = imu.read();
    std::thread::sleep(std::time::Duration::from_nanos(STALE_SCAN_NS + 10_000_000));
    let stale = imu.read().unwrap_err().to_string();
    assert!(stale.contains("no scan for") && stale.contains("iio:device0"), "{stale}");
    drop(imu);
    assert_eq!(std::fs::read_to_string(sys.join("buffer/enable")).unwrap(), "0", "disabled on drop");
}

/// Set-up errors name the file and what is wrong.
#[test]
fn a_bad_scan_type_or_a_silent_buffer_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let dev = dir.path().join("dev");
    let _fake = FakeIio::create(dir.path(), "bmi088").unwrap().with_buffer(&dev).unwrap();
    let buffer = BufferConfig { dev_root: dev, trigger: None, length: 8 };
    let cfg = IioConfig {
        device: "bmi088".into(),
        root: dir.path().into(),
        axes: Default::default(),
        buffer: Some(buffer.clone()),
    };
    // Nothing writes scans: no trigger.
    let silent = IioBufferImu::open(&cfg, &buffer).unwrap_err().to_string();
    assert!(silent.contains("no scan within 1000 ms") && silent.contains("trigger"), "{silent}");
    std::fs::write(dir.path().join("iio:device0/scan_elements/in_accel_x_type"), "le:f32/32>>0\n").unwrap();
    let bad = IioBufferImu::open(&cfg, &buffer).unwrap_err().to_string();
    assert!(bad.contains("in_accel_x_type") && bad.contains("le:f32/32>>0"), "{bad}");
}
