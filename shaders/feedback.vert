// Transform feedback of the skinned positions (tests compare them with the CPU reference).
out vec3 f_p_D;
void main() {
  vec3 n_D;
  skin(f_p_D, n_D);
  gl_Position = vec4(0.0, 0.0, 0.0, 1.0);
}
