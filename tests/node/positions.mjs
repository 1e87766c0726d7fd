// Play a BVH, glTF or FBX file in three.js (BVHLoader / GLTFLoader / FBXLoader, AnimationMixer) and print
// every joint's world position at every frame, as JSON:
//   {"names": [...], "fps": F, "positions": [[[x, y, z], ...joints], ...frames]}
// Usage: node positions.mjs FILE [FPS] [skin] [nodes]   (FPS: the frame rate to sample a glTF or
// FBX clip at; "skin": also the world positions of every vertex of the first skinned mesh, as
// three.js deforms it, at the first, middle and last frame: {"skin": {"frames": [...],
// "vertices": [...]}}; "nodes": a glTF's every node but meshes, not only its skin's bones)
import { readFile } from "node:fs/promises";
import path from "node:path";
import * as THREE from "three";
import { BVHLoader } from "three/examples/jsm/loaders/BVHLoader.js";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { FBXLoader } from "three/examples/jsm/loaders/FBXLoader.js";

const [file, fpsArg, ...flags] = process.argv.slice(2);
const skinArg = flags.includes("skin") ? "skin" : "";
const data = await readFile(file);
let root, bones, clip, fps;

if (file.toLowerCase().endsWith(".bvh")) {
  const result = new BVHLoader().parse(data.toString("utf8"));
  bones = result.skeleton.bones;
  root = new THREE.Group();
  root.add(bones[0]);
  clip = result.clip;
  const frameTime = Number(/Frame Time:\s*([-+0-9.eE]+)/i.exec(data.toString("utf8"))[1]);
  fps = 1 / frameTime;
} else if (file.toLowerCase().endsWith(".fbx")) {
  // No DOM in Node: textures are stubbed (only bones and animation are compared).
  THREE.TextureLoader.prototype.load = () => new THREE.Texture();
  const buffer = data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength);
  root = new FBXLoader().parse(buffer, path.dirname(path.resolve(file)) + "/");
  bones = [];
  root.traverse((o) => { if (o.isBone) bones.push(o); });
  clip = root.animations[0];
  fps = Number(fpsArg);
} else {
  const buffer = data.buffer.slice(data.byteOffset, data.byteOffset + data.byteLength);
  const gltf = await new Promise((resolve, reject) =>
    new GLTFLoader().parse(buffer, path.dirname(path.resolve(file)) + "/", resolve, reject));
  root = gltf.scene;
  bones = [];
  root.traverse((o) => { if (o.isBone) bones.push(o); });
  if (!bones.length || flags.includes("nodes")) {
    bones = [];
    root.traverse((o) => { if (o !== root && !o.isMesh) bones.push(o); });
  }
  clip = gltf.animations[0];
  fps = Number(fpsArg);
}

const mixer = new THREE.AnimationMixer(root);
if (clip) {
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce);  // the last frame is the clip's end, not its start again
  action.clampWhenFinished = true;
  action.play();
}
const frames = clip ? Math.round(clip.duration * fps) + 1 : 1;
let mesh = null;
root.traverse((o) => { if (o.isSkinnedMesh && !mesh) mesh = o; });
const skinFrames = skinArg === "skin" ? [...new Set([0, Math.floor(frames / 2), frames - 1])] : [];
const skin = { frames: skinFrames, vertices: [] };
const positions = [];
const v = new THREE.Vector3();
for (let i = 0; i < frames; i++) {
  mixer.setTime(i / fps);
  root.updateMatrixWorld(true);
  positions.push(bones.map((b) => b.getWorldPosition(v).toArray()));
  if (mesh && skinFrames.includes(i)) {
    mesh.skeleton.update();
    const count = mesh.geometry.attributes.position.count;
    const deformed = [];
    for (let k = 0; k < count; k++) {
      deformed.push(mesh.getVertexPosition(k, v).applyMatrix4(mesh.matrixWorld).toArray());
    }
    skin.vertices.push(deformed);
  }
}
const out = { names: bones.map((b) => b.name), fps, positions };
if (skinArg === "skin") out.skin = mesh ? skin : null;
process.stdout.write(JSON.stringify(out));
