#pragma once
// Every aiding source of the library, registered once: a configuration of all of them
// (InsAids, what InsFilter's constructor and the replay take) and the order the replay
// reports them in. A new sensor is one file in aid/ and its name here (and in the sets of
// nav/ins/ins_filter.hpp's aliases that should fuse it).
#include "uavkf/nav/ins/aid/baro.hpp"
#include "uavkf/nav/ins/aid/drag.hpp"
#include "uavkf/nav/ins/aid/flow.hpp"
#include "uavkf/nav/ins/aid/gnss.hpp"
#include "uavkf/nav/ins/aid/mag_field.hpp"
#include "uavkf/nav/ins/aid/mag_heading.hpp"
#include "uavkf/nav/ins/aid/range.hpp"
#include "uavkf/nav/ins/aid/uwb.hpp"
#include "uavkf/nav/ins/aid/zero_velocity.hpp"
#include "uavkf/nav/ins/aid_source.hpp"

namespace uavkf::nav {

using InsAids =
    AidSet<GnssAid, BaroAid, MagHeadingAid, MagFieldAid, DragAid, RangeAid, FlowAid, UwbAid, ZeroVelocityAid>;

}  // namespace uavkf::nav
