// Shared skinning of the anatomy vertex shaders (prepended after the #version line).
// Linear blend skinning and dual-quaternion skinning (Kavan, Collins, Žára, O'Sullivan 2008,
// "Geometric skinning with approximate dual quaternion blending": DLB with the antipodality
// check against the first influence, then normalisation). Mirrors anatomy::skin_structure.

uniform mat4 u_X_DA[25];     // segment skinning transforms, bind space A -> camera space D (m)
uniform vec4 u_dq_real[25];  // the same transforms as unit dual quaternions, (x, y, z, w)
uniform vec4 u_dq_dual[25];
uniform int u_skinning;      // 0 linear blend, 1 dual quaternion

layout(location = 0) in vec3 a_p_A;      // bind-pose position, m, frame A
layout(location = 1) in vec3 a_n_A;      // bind-pose unit normal, frame A
layout(location = 2) in vec4 a_weight;   // four influence weights (sum 1)
layout(location = 3) in uvec4 a_joint;   // four influence segments (JointId, < 25)
layout(location = 4) in uint a_structure;  // structure index in the model

vec3 quat_rotate(vec4 q, vec3 v) {
  return v + 2.0 * cross(q.xyz, cross(q.xyz, v) + q.w * v);
}

// Skinned position (m, frame D) and normal (unit, frame D) of this vertex.
void skin(out vec3 p_D, out vec3 n_D) {
  if (u_skinning == 0) {
    mat4 X = a_weight.x * u_X_DA[a_joint.x] + a_weight.y * u_X_DA[a_joint.y] +
             a_weight.z * u_X_DA[a_joint.z] + a_weight.w * u_X_DA[a_joint.w];
    p_D = (X * vec4(a_p_A, 1.0)).xyz;
    // The blended linear part is not a rotation; its inverse transpose is the exact normal
    // map, but for blends of rotations the linear part itself is within a scale of it.
    n_D = normalize(mat3(X) * a_n_A);
  } else {
    vec4 r0 = u_dq_real[a_joint.x];
    vec4 r1 = u_dq_real[a_joint.y];
    vec4 r2 = u_dq_real[a_joint.z];
    vec4 r3 = u_dq_real[a_joint.w];
    // Antipodality: flip each rotation into the hemisphere of the first influence.
    float w0 = a_weight.x;
    float w1 = dot(r1, r0) < 0.0 ? -a_weight.y : a_weight.y;
    float w2 = dot(r2, r0) < 0.0 ? -a_weight.z : a_weight.z;
    float w3 = dot(r3, r0) < 0.0 ? -a_weight.w : a_weight.w;
    vec4 r = w0 * r0 + w1 * r1 + w2 * r2 + w3 * r3;
    vec4 d = w0 * u_dq_dual[a_joint.x] + w1 * u_dq_dual[a_joint.y] + w2 * u_dq_dual[a_joint.z] +
             w3 * u_dq_dual[a_joint.w];
    float len = length(r);
    r /= len;
    d /= len;
    // t = 2 · vec(d · r*): the component of d along r (removed by the CPU reference) cancels.
    vec3 t = 2.0 * (r.w * d.xyz - d.w * r.xyz + cross(r.xyz, d.xyz));
    p_D = quat_rotate(r, a_p_A) + t;
    n_D = quat_rotate(r, a_n_A);
  }
}
