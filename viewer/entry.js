// The parts of three.js the viewer uses; esbuild bundles them into one minified IIFE (global THREE).
export {
  Scene, PerspectiveCamera, OrthographicCamera, WebGLRenderer, Color, Vector3, Matrix4, Quaternion,
  BufferGeometry, Float32BufferAttribute, BufferAttribute, Points, PointsMaterial, LineSegments, LineBasicMaterial,
  Mesh, MeshLambertMaterial, MeshBasicMaterial, MeshPhongMaterial, BoxGeometry, InstancedMesh, Object3D, Group,
  AmbientLight, DirectionalLight, HemisphereLight, EdgesGeometry, Raycaster, Vector2, Spherical, DoubleSide,
  SphereGeometry, AxesHelper, GridHelper,
} from "three";
