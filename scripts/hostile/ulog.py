"""ULog bytes built message by message (PX4's "ULog File Format"): the hostile corpus's
amplifiers and the ULog fuzz target's small seeds are made with it."""
import struct

MAGIC = b"ULog\x01\x12\x35"


def header(version=1, timestamp_us=0):
    return MAGIC + bytes([version]) + struct.pack("<Q", timestamp_us)


def message(kind, body):
    """One message: uint16 size, uint8 type, body (the size field wraps past 65535 bytes,
    which is itself a malformed case)."""
    return struct.pack("<HB", len(body) & 0xFFFF, ord(kind)) + body


def flag_bits():
    return message("B", bytes(40))


def fmt(text):
    return message("F", text.encode())


def info(key, value):
    """An 'I' message: "type name" key and its raw value."""
    k = key.encode()
    return message("I", bytes([len(k)]) + k + value)


def parameter_float(name, value):
    k = f"float {name}".encode()
    return message("P", bytes([len(k)]) + k + struct.pack("<f", value))


def add_logged(msg_id, name, multi_id=0):
    return message("A", bytes([multi_id]) + struct.pack("<H", msg_id) + name.encode())


def data(msg_id, row):
    return message("D", struct.pack("<H", msg_id) + row)


def sensor_combined_log(samples=50, rate_hz=250.0, t0_us=1_000_000):
    """A small valid log: PX4's sensor_combined at rate_hz (hover: gravity on -z), enough for
    the reader and the conversion to produce an IMU stream."""
    out = header() + flag_bits()
    out += fmt("sensor_combined:uint64_t timestamp;float[3] gyro_rad;uint32_t gyro_integral_dt;"
               "int32_t accelerometer_timestamp_relative;float[3] accelerometer_m_s2;"
               "uint32_t accelerometer_integral_dt")
    out += parameter_float("EKF2_MAG_DECL", 2.5)
    out += add_logged(0, "sensor_combined")
    dt_us = int(1e6 / rate_hz)
    for k in range(samples):
        out += data(0, struct.pack("<Q3fIi3fI", t0_us + k * dt_us, 0.001, -0.002, 0.0005, dt_us, 0,
                                   0.02, -0.03, -9.80665, dt_us))
    return out
