// PushT on @mujoco/mujoco (wasm): the model, reset, step, observation, success and coverage
// of PushTEnv (curriculum/common/envs/pusht/pusht_env.py), in the same order of operations.
// `env` is the config the book build writes from PushTEnv itself (constants, obs layout,
// T geometry), so no number of the task is restated in JavaScript.

import { compileLayout, observation } from "./obs.js";
import { coverage } from "./tgeom.js";

const JOINTS = ["pusher_x", "pusher_y", "block_x", "block_y", "block_yaw"];

function wrapAngle(a) {
  // numpy's (a + pi) % (2 pi) - pi: fmod, then the divisor added once to a negative remainder.
  const period = 2 * Math.PI;
  let m = (a + Math.PI) % period;
  if (m < 0) m += period;
  return m - Math.PI;
}

export class PushT {
  /** `mujoco`: the loaded wasm module; `xml`: pusht.xml's text; `env`: the build's config. */
  constructor(mujoco, xml, env) {
    this.mujoco = mujoco;
    this.env = env;
    this.model = mujoco.MjModel.from_xml_string(xml);
    this.data = new mujoco.MjData(this.model);
    this.substeps = Math.round(1 / (env.control_hz * this.model.opt.timestep));
    const jointType = mujoco.mjtObj.mjOBJ_JOINT.value;
    this.adr = {};
    for (const name of JOINTS) {
      const id = mujoco.mj_name2id(this.model, jointType, name);
      if (id < 0) throw new Error(`pusht.xml has no joint ${name}`);
      this.adr[name] = { qpos: this.model.jnt_qposadr[id], dof: this.model.jnt_dofadr[id] };
    }
    this.blockBody = mujoco.mj_name2id(this.model, mujoco.mjtObj.mjOBJ_BODY.value, "block");
    this.readers = compileLayout(env.obs_layout);
    this.stateSpec = mujoco.mjtState.mjSTATE_INTEGRATION.value;
    this.steps = 0;
  }

  delete() {
    this.data.delete();
    this.model.delete();
  }

  // ---- state (typed-array views are re-read each time: wasm memory may have grown) -------
  q(name) { return this.data.qpos[this.adr[name].qpos]; }

  blockPose() { return [this.q("block_x"), this.q("block_y"), this.q("block_yaw")]; }

  pusherXY() { return [this.q("pusher_x"), this.q("pusher_y")]; }

  scene() {
    const [blockX, blockY, blockYaw] = this.blockPose();
    const [pusherX, pusherY] = this.pusherXY();
    const [targetX, targetY, targetYaw] = this.env.target_pose;
    return { pusherX, pusherY, blockX, blockY, blockYaw, targetX, targetY, targetYaw };
  }

  obs() { return observation(this.readers, this.scene()); }

  info() {
    const [bx, by, yaw] = this.blockPose();
    const [tx, ty, tyaw] = this.env.target_pose;
    const posErr = Math.hypot(bx - tx, by - ty);
    const yawErr = Math.abs(wrapAngle(yaw - tyaw));
    return {
      pos_err: posErr,
      yaw_err: yawErr,
      success: posErr < this.env.pos_tol && yawErr < this.env.yaw_tol,
      coverage: coverage(this.env.t_rects, this.env.t_area, [bx, by, yaw], this.env.target_pose),
    };
  }

  /** The integration state (mjSTATE_INTEGRATION: time, qpos, qvel, act, warm-start, ctrl, ...). */
  getState() {
    // An out parameter lives in wasm memory: a DoubleBuffer, copied out, then freed.
    const buffer = new this.mujoco.DoubleBuffer(this.mujoco.mj_stateSize(this.model, this.stateSpec));
    try {
      this.mujoco.mj_getState(this.model, this.data, buffer, this.stateSpec);
      return Float64Array.from(buffer.GetView());
    } finally {
      buffer.delete();
    }
  }

  setState(state) {
    this.mujoco.mj_setState(this.model, this.data, Float64Array.from(state), this.stateSpec);
  }

  // ---- episode ---------------------------------------------------------------------------
  /** PushTEnv.reset after its start was drawn: `start` = [block x, y, yaw, pusher x, y]. */
  reset(start) {
    const [bx, by, yaw, px, py] = start;
    this.mujoco.mj_resetData(this.model, this.data);
    const qpos = this.data.qpos;
    qpos[this.adr.block_x.qpos] = bx;
    qpos[this.adr.block_y.qpos] = by;
    qpos[this.adr.block_yaw.qpos] = yaw;
    qpos[this.adr.pusher_x.qpos] = px;
    qpos[this.adr.pusher_y.qpos] = py;
    this.mujoco.mj_forward(this.model, this.data);
    this.steps = 0;
    return this.obs();
  }

  /** PushTEnv.step: a velocity command held for 1 / CONTROL_HZ s. Returns {obs, reward, done, info}. */
  step(action) {
    if (action.length !== 2) throw new Error(`PushT.step: action must have 2 numbers, got ${action.length}`);
    if (!Array.from(action).every(Number.isFinite)) throw new Error(`PushT.step: action must be finite, got ${Array.from(action)}`);
    const ctrl = this.data.ctrl;
    for (let i = 0; i < 2; i++) ctrl[i] = Math.min(1, Math.max(-1, action[i])) * this.env.max_speed;
    for (let i = 0; i < this.substeps; i++) this.mujoco.mj_step(this.model, this.data);
    this.steps += 1;
    const info = this.info();
    const done = info.success || this.steps >= this.env.max_steps;
    return { obs: this.obs(), reward: info.coverage - 1, done, info };
  }

  // ---- the reader's hand -----------------------------------------------------------------
  /** Put the block at (x, y, yaw) at rest, as a hand would place it; the pusher stays. */
  placeBlock(x, y, yaw) {
    const qpos = this.data.qpos, qvel = this.data.qvel;
    const lim = this.env.drag_half; // where the pusher can still get at it
    qpos[this.adr.block_x.qpos] = Math.min(lim, Math.max(-lim, x));
    qpos[this.adr.block_y.qpos] = Math.min(lim, Math.max(-lim, y));
    qpos[this.adr.block_yaw.qpos] = wrapAngle(yaw);
    for (const name of ["block_x", "block_y", "block_yaw"]) qvel[this.adr[name].dof] = 0;
    this.mujoco.mj_forward(this.model, this.data);
  }
}
