#include "embree_scene.h"

#include "mimic/errors.h"

namespace mimic::detail {

RTCDevice embree_device() {
  static RTCDevice device = rtcNewDevice("verbose=0");
  if (!device) throw SolverError("TriangleBvh: Embree could not create a device");
  return device;
}

RTCScene embree_triangle_scene(RTCDevice device, const Points& vertices,
                               const Triangles& triangles) {
  RTCScene scene = rtcNewScene(device);
  // The quickest build. Not RTC_SCENE_FLAG_COMPACT: it saves memory, but built no faster and
  // traced a refined head's rays more slowly (docs/architecture.md).
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_LOW);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0,
                                                         RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                         static_cast<size_t>(vertices.rows())));
  auto* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0,
                                                            RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                            static_cast<size_t>(triangles.rows())));
#pragma omp parallel for schedule(static)
  for (Eigen::Index i = 0; i < vertices.rows(); ++i) {
    for (int d = 0; d < 3; ++d) vb[3 * i + d] = static_cast<float>(vertices(i, d));
  }
#pragma omp parallel for schedule(static)
  for (Eigen::Index f = 0; f < triangles.rows(); ++f) {
    for (int d = 0; d < 3; ++d) ib[3 * f + d] = static_cast<unsigned>(triangles(f, d));
  }
  rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_LOW);
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);
  if (rtcGetDeviceError(device) != RTC_ERROR_NONE) {
    rtcReleaseScene(scene);
    throw SolverError("TriangleBvh: Embree failed to build the ray-casting BVH");
  }
  return scene;
}

}  // namespace mimic::detail
