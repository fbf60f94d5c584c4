// A downstream program on every layer (uavkf::uavkf): a KF step, a simulated hover and its
// log written and read back (io, with HDF5 linked behind it).
#include <filesystem>

#include <uavkf/uavkf.hpp>

int main(int argc, char** argv) {
  using namespace uavkf;
  Kf kf{ConstantVelocity<1>{.q = 0.1}};
  Gaussian<Vec<2>> belief{Vec<2>::Zero(), Mat<2, 2>::Identity()};
  if (kf.predict(belief, 0.1) != Status::Accepted) return 1;
  const auto report = kf.update(belief, PositionMeasurement<1>{}, Vec<1>(0.5), Mat<1, 1>(0.04));
  if (report.status != Status::Accepted) return 1;
  sim::SimulationConfig config;
  config.duration_s = 1.0;
  const FlightLog log = sim::simulate(config);
  const std::filesystem::path dir = argc > 1 ? argv[1] : "consumer_log";
  io::write_flight_log(dir, log);
  return io::read_flight_log(dir).imu.size() == log.imu.size() && !log.imu.empty() ? 0 : 1;
}
