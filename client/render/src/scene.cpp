// Scene: the built-in scenes and the assimp loader.
#include "ls/render/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <system_error>

#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>

namespace ls::render {

namespace {

constexpr float kPi = 3.14159265358979f;

glm::mat4 toGlm(const aiMatrix4x4& m) {
  // assimp is row-major (a1..a4 the first row), GLM column-major.
  return glm::mat4(m.a1, m.b1, m.c1, m.d1, m.a2, m.b2, m.c2, m.d2, m.a3, m.b3, m.c3, m.d3, m.a4,
                   m.b4, m.c4, m.d4);
}

Material materialOf(const aiMaterial* m) {
  Material out;
  if (m == nullptr) return out;
  aiColor4D base;
  aiColor3D diffuse;
  if (m->Get(AI_MATKEY_BASE_COLOR, base) == AI_SUCCESS) {
    out.albedo = glm::vec3(base.r, base.g, base.b);
  } else if (m->Get(AI_MATKEY_COLOR_DIFFUSE, diffuse) == AI_SUCCESS) {
    out.albedo = glm::vec3(diffuse.r, diffuse.g, diffuse.b);
  }
  float roughness = 0.0f, metallic = 0.0f, shininess = 0.0f;
  aiColor3D specular;
  if (m->Get(AI_MATKEY_ROUGHNESS_FACTOR, roughness) == AI_SUCCESS) {
    // glTF metallic-roughness: a dielectric's lobe has F0 = 0.04; metals put the base colour
    // into the lobe (here: its mean) and lose the diffuse part.
    out.roughness = roughness;
    if (m->Get(AI_MATKEY_METALLIC_FACTOR, metallic) != AI_SUCCESS) metallic = 0.0f;
    metallic = std::clamp(metallic, 0.0f, 1.0f);
    const float baseMean = (out.albedo.x + out.albedo.y + out.albedo.z) / 3.0f;
    out.specular = 0.04f * (1.0f - metallic) + baseMean * metallic;
    out.albedo *= (1.0f - metallic);
  } else if (m->Get(AI_MATKEY_SHININESS, shininess) == AI_SUCCESS && shininess > 0.0f) {
    // Phong exponent n -> roughness with n = 2 / r^2 - 2.
    out.roughness = std::sqrt(2.0f / (shininess + 2.0f));
    if (m->Get(AI_MATKEY_COLOR_SPECULAR, specular) == AI_SUCCESS) {
      out.specular = (specular.r + specular.g + specular.b) / 3.0f;
    }
  }
  out.albedo = glm::clamp(out.albedo, glm::vec3(0.0f), glm::vec3(1.0f));
  out.specular = std::clamp(out.specular, 0.0f, 1.0f);
  out.roughness = std::clamp(out.roughness, 0.02f, 1.0f);
  return out;
}

void collect(const aiScene* s, const aiNode* node, const glm::mat4& parent,
             std::vector<Mesh>& out) {
  const glm::mat4 world = parent * toGlm(node->mTransformation);
  const glm::mat3 normalMatrix = glm::transpose(glm::inverse(glm::mat3(world)));
  for (unsigned k = 0; k < node->mNumMeshes; ++k) {
    const aiMesh* am = s->mMeshes[node->mMeshes[k]];
    if (am == nullptr || am->mNumVertices == 0 || !am->HasNormals()) continue;
    Mesh m;
    m.name = am->mName.C_Str();
    m.material = materialOf(am->mMaterialIndex < s->mNumMaterials
                                ? s->mMaterials[am->mMaterialIndex]
                                : nullptr);
    m.positions.reserve(am->mNumVertices);
    m.normals.reserve(am->mNumVertices);
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& p = am->mVertices[v];
      const aiVector3D& nn = am->mNormals[v];
      m.positions.push_back(glm::vec3(world * glm::vec4(p.x, p.y, p.z, 1.0f)));
      glm::vec3 nw = normalMatrix * glm::vec3(nn.x, nn.y, nn.z);
      const float len = glm::length(nw);
      m.normals.push_back(len > 0.0f && std::isfinite(len) ? nw / len : glm::vec3(0, 0, 1));
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines after triangulation
      m.indices.insert(m.indices.end(), face.mIndices, face.mIndices + 3);
    }
    if (!m.indices.empty()) out.push_back(std::move(m));
  }
  for (unsigned c = 0; c < node->mNumChildren; ++c) collect(s, node->mChildren[c], world, out);
}

Bounds boundsOf(const std::vector<Mesh>& meshes) {
  Bounds b;
  b.min = glm::vec3(std::numeric_limits<float>::max());
  b.max = glm::vec3(-std::numeric_limits<float>::max());
  bool any = false;
  for (const Mesh& m : meshes) {
    for (const glm::vec3& p : m.positions) {
      b.min = glm::min(b.min, p);
      b.max = glm::max(b.max, p);
      any = true;
    }
  }
  if (!any) b = Bounds{};
  return b;
}

// Moves and scales meshes so their bounding radius is `radius`, centred over (cx, cy) and
// resting on z = 0.
void placeOnGround(std::vector<Mesh>& meshes, float radius, float cx, float cy) {
  const Bounds b = boundsOf(meshes);
  const float r = b.radius();
  const float scale = r > 0.0f ? radius / r : 1.0f;
  const glm::vec3 c = b.centre();
  for (Mesh& m : meshes) {
    for (glm::vec3& p : m.positions) {
      p = (p - glm::vec3(c.x, c.y, b.min.z)) * scale + glm::vec3(cx, cy, 0.0f);
    }
  }
}

Result<std::vector<Mesh>> readMeshes(const std::filesystem::path& file, bool yUp) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    return Error{file.string() + ": no such file"};
  }
  Assimp::Importer importer;
  const aiScene* s = importer.ReadFile(
      file.string(), aiProcess_Triangulate | aiProcess_GenSmoothNormals |
                         aiProcess_JoinIdenticalVertices | aiProcess_SortByPType);
  if (s == nullptr) {
    std::string why = importer.GetErrorString();
    std::replace(why.begin(), why.end(), '\n', ' ');
    return Error{file.string() + ": cannot read scene (" + why + ")"};
  }
  if ((s->mFlags & AI_SCENE_FLAGS_INCOMPLETE) != 0 || s->mRootNode == nullptr) {
    return Error{file.string() + ": incomplete scene"};
  }
  // y up -> z up: rotate +90 degrees about x (y -> z, z -> -y).
  glm::mat4 root(1.0f);
  if (yUp) root = glm::mat4(1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1);
  std::vector<Mesh> meshes;
  collect(s, s->mRootNode, root, meshes);
  if (meshes.empty()) return Error{file.string() + ": no triangle meshes"};
  return meshes;
}

}  // namespace

float Bounds::radius() const { return 0.5f * glm::length(max - min); }

Mesh makeSphere(const glm::vec3& centre, float radius, int slices, int stacks,
                const Material& material) {
  Mesh m;
  m.name = "sphere";
  m.material = material;
  slices = std::max(slices, 3);
  stacks = std::max(stacks, 2);
  for (int i = 0; i <= stacks; ++i) {
    const float theta = kPi * static_cast<float>(i) / static_cast<float>(stacks);
    for (int j = 0; j <= slices; ++j) {
      const float phi = 2.0f * kPi * static_cast<float>(j) / static_cast<float>(slices);
      const glm::vec3 n(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                        std::cos(theta));
      m.normals.push_back(n);
      m.positions.push_back(centre + radius * n);
    }
  }
  const auto row = static_cast<std::uint32_t>(slices + 1);
  for (int i = 0; i < stacks; ++i) {
    for (int j = 0; j < slices; ++j) {
      const std::uint32_t a = static_cast<std::uint32_t>(i) * row + static_cast<std::uint32_t>(j);
      const std::uint32_t b = a + row;
      m.indices.insert(m.indices.end(), {a, b, a + 1, a + 1, b, b + 1});
    }
  }
  return m;
}

Bounds Scene::bounds() const { return boundsOf(meshes_); }

void Scene::addGround(float cx, float cy, float halfExtent, const Material& material) {
  Mesh g;
  g.name = "ground";
  g.material = material;
  g.castsShadow = false;
  const float h = halfExtent;
  g.positions = {{cx - h, cy - h, 0.0f}, {cx + h, cy - h, 0.0f}, {cx + h, cy + h, 0.0f},
                 {cx - h, cy + h, 0.0f}};
  g.normals.assign(4, glm::vec3(0.0f, 0.0f, 1.0f));
  g.indices = {0, 1, 2, 0, 2, 3};
  meshes_.push_back(std::move(g));
}

void Scene::frameCamera() {
  // Frame the objects (not the ground): their bounds, from the -y side, 30 degrees up.
  std::vector<Mesh> objects;
  for (const Mesh& m : meshes_) {
    if (m.name != "ground") objects.push_back(m);
  }
  const Bounds b = boundsOf(objects.empty() ? meshes_ : objects);
  const float r = std::max(b.radius(), 1e-3f);
  const float fov = camera_.fovYDegrees * kPi / 180.0f;
  const float dist = r / std::sin(0.5f * fov) * 1.1f;
  const float elev = 30.0f * kPi / 180.0f;
  camera_.target = b.centre();
  camera_.eye = b.centre() + dist * glm::vec3(0.0f, -std::cos(elev), std::sin(elev));
  camera_.up = glm::vec3(0.0f, 0.0f, 1.0f);
  camera_.nearPlane = std::max(1e-3f, 0.01f * dist);
  camera_.farPlane = 20.0f * dist + 10.0f * r;
}

Scene Scene::builtIn(const SceneOptions& options) {
  Scene s;
  const std::filesystem::path dir =
      options.dataDir.empty() ? std::filesystem::path(LS_RENDER_DATA_DIR) : options.dataDir;
  Material bunnyMat;
  bunnyMat.albedo = glm::vec3(0.75f, 0.72f, 0.68f);
  bunnyMat.specular = 0.04f;
  bunnyMat.roughness = 0.6f;
  auto bunny = readMeshes(dir / "models" / "bunny.glb", true);
  std::vector<Mesh> objects;
  if (bunny.ok()) {
    objects = std::move(bunny.value());
    for (Mesh& m : objects) {
      m.material = bunnyMat;
      m.name = "bunny";
    }
    placeOnGround(objects, 0.9f, -0.9f, 0.0f);
  } else {
    s.warning_ = bunny.error() + "; a sphere stands in for the bunny";
    objects.push_back(makeSphere({-0.9f, 0.0f, 0.6f}, 0.6f, 48, 24, bunnyMat));
  }
  Material sphereMat;
  sphereMat.albedo = glm::vec3(0.55f, 0.12f, 0.1f);
  sphereMat.specular = 0.35f;
  sphereMat.roughness = 0.25f;
  objects.push_back(makeSphere({0.9f, 0.0f, 0.6f}, 0.6f, 64, 32, sphereMat));
  s.meshes_ = std::move(objects);
  s.finish(options, 6.0f);
  return s;
}

void Scene::finish(const SceneOptions& options, float groundHalfExtent) {
  if (options.roughness) {
    for (Mesh& m : meshes_) m.material.roughness = std::clamp(*options.roughness, 0.02f, 1.0f);
  }
  frameCamera();
  if (options.ground) {
    Material ground;
    ground.albedo = glm::vec3(0.5f);
    addGround(0.0f, 0.0f, groundHalfExtent, ground);
  }
}

Result<Scene> Scene::load(const std::filesystem::path& file, const SceneOptions& options) {
  auto meshes = readMeshes(file, options.yUp);
  if (!meshes.ok()) return Error{meshes.error()};
  Scene s;
  s.meshes_ = std::move(meshes.value());
  placeOnGround(s.meshes_, 2.0f, 0.0f, 0.0f);
  s.finish(options, 8.0f);
  return s;
}

Scene Scene::sphereAbovePlane(const SceneOptions& options, float halfExtent) {
  Scene s;
  Material lambert;
  lambert.albedo = glm::vec3(0.5f);
  lambert.specular = 0.0f;
  if (options.roughness) lambert.roughness = std::clamp(*options.roughness, 0.02f, 1.0f);
  s.meshes_.push_back(makeSphere({0.0f, 0.0f, 1.5f}, 1.0f, 96, 48, lambert));
  if (options.ground) s.addGround(0.0f, 0.0f, halfExtent, lambert);
  // Looking down from above and a little to the side, the whole plane in view.
  s.camera_.target = glm::vec3(0.0f, 0.0f, 0.0f);
  s.camera_.eye = glm::vec3(0.0f, -0.35f * halfExtent, 2.6f * halfExtent);
  s.camera_.up = glm::vec3(0.0f, 0.0f, 1.0f);
  s.camera_.fovYDegrees = 45.0f;
  s.camera_.nearPlane = 0.1f;
  s.camera_.farPlane = 10.0f * halfExtent;
  return s;
}

}  // namespace ls::render
