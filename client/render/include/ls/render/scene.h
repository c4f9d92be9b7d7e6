#pragma once
// Scene: triangle meshes in world space (z up, metres-like units), each with one material, plus
// a camera framing them. Built in (bunny + sphere on a ground plane), the paper's Figure-6 scene
// (a unit sphere centred 1.5 above z = 0, ls_core's ShadowScene) or loaded through assimp
// (glTF 2.0, OBJ, PLY, ...). Plain data: the renderer uploads it.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "ls/core/result.h"

namespace ls::render {

/// Lambert plus a normalised Blinn-Phong lobe:
/// f = albedo / pi + specular (n + 8) / (8 pi) (n.h)^n with exponent n = 2 / roughness^2 - 2.
struct Material {
  glm::vec3 albedo{0.8f};  ///< diffuse reflectance, [0, 1] per channel
  float specular = 0.0f;   ///< weight of the glossy lobe, [0, 1] (0: pure Lambert)
  float roughness = 0.5f;  ///< (0, 1]; clamped to [0.02, 1] by the renderer
};

struct Mesh {
  std::string name;
  std::vector<glm::vec3> positions;  ///< world space
  std::vector<glm::vec3> normals;    ///< unit, one per position
  std::vector<std::uint32_t> indices;  ///< triangles, 3 per face
  Material material;
  /// Drawn into the shadow maps. The ground plane z = 0 (addGround) casts none: every light is
  /// above it, so it can only receive; the maps are fitted to the casters alone.
  bool castsShadow = true;
};

struct Bounds {
  glm::vec3 min{0.0f}, max{0.0f};
  glm::vec3 centre() const { return 0.5f * (min + max); }
  float radius() const;  ///< half the diagonal
};

struct Camera {
  glm::vec3 eye{0.0f, -6.0f, 3.0f};
  glm::vec3 target{0.0f};
  glm::vec3 up{0.0f, 0.0f, 1.0f};
  float fovYDegrees = 45.0f;  ///< vertical field of view
  float nearPlane = 0.05f, farPlane = 100.0f;
};

struct SceneOptions {
  bool ground = true;                ///< add the ground plane (z = 0) under the objects
  std::optional<float> roughness;    ///< overrides every material's roughness (--roughness)
  /// Folder holding models/bunny.glb for builtIn(); empty: the source tree's data/.
  std::filesystem::path dataDir;
  /// load(): the file's up axis is +y (glTF's convention; also taken for OBJ/PLY) and is turned
  /// to +z; false: the file is z up already.
  bool yUp = true;
};

class Scene {
 public:
  /// The bunny (data/models/bunny.glb) and a glossy sphere side by side on a ground plane, the
  /// camera framing them. If the bunny cannot be read, a second sphere takes its place (the
  /// reason is in warning()), so the default scene always shows something.
  static Scene builtIn(const SceneOptions& options);
  /// Every mesh of the file through assimp, scaled to a 2-unit bounding radius and set on the
  /// ground (lowest point at z = 0, centred over the origin). A missing, unreadable or empty file
  /// is an error of one line ("FILE: ...").
  static Result<Scene> load(const std::filesystem::path& file, const SceneOptions& options);
  /// The paper's Figure-6 scene: a Lambert sphere of radius 1 centred (0, 0, 1.5) above the
  /// plane z = 0 spanning [-halfExtent, halfExtent]^2 (albedo 0.5 both), camera looking down on it.
  static Scene sphereAbovePlane(const SceneOptions& options, float halfExtent = 4.0f);

  const std::vector<Mesh>& meshes() const { return meshes_; }
  std::vector<Mesh>& meshes() { return meshes_; }
  const Camera& camera() const { return camera_; }
  Camera& camera() { return camera_; }
  Bounds bounds() const;  ///< of every mesh
  /// A non-fatal note from building the scene (empty when none).
  const std::string& warning() const { return warning_; }

  /// Adds the ground plane z = 0 as a square of half-size `halfExtent` around (cx, cy).
  void addGround(float cx, float cy, float halfExtent, const Material& material);
  /// Aims the camera at the bounds from the -y side, 30 degrees above the horizon.
  void frameCamera();

 private:
  /// What both constructors end with: --roughness on every material, the camera framed on the
  /// objects, then the ground plane (half extent `groundHalfExtent`) unless --no-ground.
  void finish(const SceneOptions& options, float groundHalfExtent);
  std::vector<Mesh> meshes_;
  Camera camera_;
  std::string warning_;
};

/// A UV sphere (stacks x slices) of the given centre and radius.
Mesh makeSphere(const glm::vec3& centre, float radius, int slices, int stacks,
                const Material& material);

}  // namespace ls::render
