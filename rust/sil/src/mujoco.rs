//! MuJoCo for the plant: the library the `mujoco` Python package loaded (dlopen, so
//! both use one instance), checked to be the version the bindings were generated for,
//! and one model + data pair read and written through the header-generated structs.
//!
//! Every index into an array of mjModel/mjData is checked against the size the model
//! declares; an index out of range reads NaN (or -1) and writes nothing.

// FFI into libmujoco: the raw mjModel / mjData pointers and the functions of the library.
#![allow(unsafe_code)]

use std::ffi::{c_int, CString};
use std::path::Path;

use crate::error::SilError;
use crate::mujoco_sys::{mjContact, mjData, mjModel, mjVERSION_HEADER, mjtObj, MujocoLib};

/// The functions of one loaded libmujoco, of the version of the bindings' headers.
pub struct Mujoco {
    lib: MujocoLib,
}

impl Mujoco {
    /// Opens the library at `path` (the one the Python package loaded: dlopen gives the
    /// same instance) and checks its version against the headers the bindings came from.
    pub fn load(path: &Path) -> Result<Mujoco, SilError> {
        let shown = path.display().to_string();
        // SAFETY: the functions' signatures are those of the headers of this very version
        // (checked right below before any other call); loading runs no new initialisers
        // when the library is already loaded.
        let lib = unsafe { MujocoLib::new(path) }
            .map_err(|e| SilError::Library { path: shown.clone(), reason: e.to_string() })?;
        // SAFETY: mj_version takes nothing and has had this signature since MuJoCo 1.
        let library = unsafe { lib.mj_version() };
        if i64::from(library) != i64::from(mjVERSION_HEADER) {
            return Err(SilError::Version { path: shown, library, headers: mjVERSION_HEADER });
        }
        Ok(Mujoco { lib })
    }
}

/// A model and its data, as MuJoCo allocated them (owned elsewhere: by the Python objects).
pub struct Physics {
    mj: Mujoco,
    m: *mut mjModel,
    d: *mut mjData,
    /// made by `load_xml` (freed on drop), not borrowed from the Python objects
    owned: bool,
}

// SAFETY: MuJoCo's model and data are plain memory with no thread affinity. Every write
// (stepping, ctrl, forces, friction) takes `&mut self`; the `&self` methods only read (and
// call MuJoCo functions that take const pointers), so shared references may cross threads.
unsafe impl Send for Physics {}
// SAFETY: as above.
unsafe impl Sync for Physics {}

/// A contact of the current step: its geoms and the z component of its normal.
#[derive(Clone, Copy, Debug)]
pub struct ContactGeoms {
    /// The two geoms.
    pub geom: [usize; 2],
    /// World z of the contact normal (row 0 of the contact frame).
    pub normal_z: f64,
}

fn size(n: i64) -> usize {
    usize::try_from(n).unwrap_or(0)
}

impl Physics {
    /// # Safety
    /// `model` and `data` point to a live mjModel and an mjData made for it, that stay
    /// alive and are not freed or reallocated while this Physics exists.
    pub unsafe fn new(mj: Mujoco, model: usize, data: usize) -> Result<Physics, SilError> {
        if model == 0 || data == 0 {
            return Err(SilError::Value("null mjModel or mjData".into()));
        }
        Ok(Physics { mj, m: model as *mut mjModel, d: data as *mut mjData, owned: false })
    }

    /// Compiles an MJCF file into a model and data of its own (for use without Python).
    pub fn load_xml(mj: Mujoco, path: &Path) -> Result<Physics, SilError> {
        let shown = path.display().to_string();
        let c = CString::new(shown.clone()).map_err(|_| SilError::Value(format!("bad path {shown:?}")))?;
        let mut err = vec![0 as std::ffi::c_char; 1000];
        // SAFETY: NUL-terminated path, an error buffer of the size given, no VFS.
        let m = unsafe { mj.lib.mj_loadXML(c.as_ptr(), std::ptr::null(), err.as_mut_ptr(), err.len() as c_int) };
        if m.is_null() {
            // SAFETY: MuJoCo NUL-terminates the message within the buffer.
            let msg = unsafe { std::ffi::CStr::from_ptr(err.as_ptr()) }.to_string_lossy().into_owned();
            return Err(SilError::Model(format!("{shown}: {msg}")));
        }
        // SAFETY: a model MuJoCo just compiled.
        let d = unsafe { mj.lib.mj_makeData(m) };
        if d.is_null() {
            // SAFETY: as above; freed once.
            unsafe { mj.lib.mj_deleteModel(m) };
            return Err(SilError::Model(format!("{shown}: mj_makeData failed")));
        }
        Ok(Physics { mj, m, d, owned: true })
    }

    /// Resets the data to keyframe `name` and runs forward (as wheelleg.model.Robot.reset).
    pub fn reset_keyframe(&mut self, name: &str) -> Result<(), SilError> {
        let key = self.id(mjtObj::mjOBJ_KEY, name)?;
        // SAFETY: live model and data, key < nkey (from mj_name2id).
        unsafe {
            self.mj.lib.mj_resetDataKeyframe(self.m, self.d, key as c_int);
            self.mj.lib.mj_forward(self.m, self.d);
        }
        Ok(())
    }

    fn model(&self) -> &mjModel {
        // SAFETY: live for our lifetime (contract of `new`).
        unsafe { &*self.m }
    }

    fn data(&self) -> &mjData {
        // SAFETY: as above.
        unsafe { &*self.d }
    }

    /// One whole physics step.
    pub fn step(&mut self) {
        // SAFETY: live model and data (contract of `new`).
        unsafe { self.mj.lib.mj_step(self.m, self.d) }
    }

    /// The first half of a step: positions and velocities → forces are not yet known.
    pub fn step1(&mut self) {
        // SAFETY: as above.
        unsafe { self.mj.lib.mj_step1(self.m, self.d) }
    }

    /// The second half of a step (after the controls are written).
    pub fn step2(&mut self) {
        // SAFETY: as above.
        unsafe { self.mj.lib.mj_step2(self.m, self.d) }
    }

    /// The id of a named element, or an error naming what is missing.
    pub fn id(&self, obj: mjtObj, name: &str) -> Result<usize, SilError> {
        let what = format!("{obj:?}").trim_start_matches("mjOBJ_").to_lowercase();
        let c = CString::new(name).map_err(|_| SilError::Value(format!("bad {what} name {name:?}")))?;
        // SAFETY: live model, NUL-terminated name.
        let id = unsafe { self.mj.lib.mj_name2id(self.m, obj as c_int, c.as_ptr()) };
        usize::try_from(id).map_err(|_| SilError::Model(format!("the model has no {what} {name:?}")))
    }

    // -- model arrays ----------------------------------------------------------------------
    /// qpos address of a joint.
    pub fn jnt_qposadr(&self, j: usize) -> usize {
        let m = self.model();
        int_at(m.jnt_qposadr, size(m.njnt), j)
    }

    /// dof address of a joint.
    pub fn jnt_dofadr(&self, j: usize) -> usize {
        let m = self.model();
        int_at(m.jnt_dofadr, size(m.njnt), j)
    }

    /// (address, dimension) of a sensor in sensordata.
    pub fn sensor(&self, s: usize) -> (usize, usize) {
        let m = self.model();
        let n = size(m.nsensor);
        (int_at(m.sensor_adr, n, s), int_at(m.sensor_dim, n, s))
    }

    /// The body a geom belongs to.
    pub fn geom_body(&self, g: usize) -> usize {
        let m = self.model();
        int_at(m.geom_bodyid, size(m.ngeom), g)
    }

    /// The root body of a body's tree.
    pub fn body_root(&self, b: usize) -> usize {
        let m = self.model();
        int_at(m.body_rootid, size(m.nbody), b)
    }

    /// geom_size[g][k].
    pub fn geom_size(&self, g: usize, k: usize) -> f64 {
        let m = self.model();
        num_at(m.geom_size, 3 * size(m.ngeom), 3 * g + k)
    }

    /// Sliding friction of a geom.
    pub fn geom_friction(&self, g: usize) -> f64 {
        let m = self.model();
        num_at(m.geom_friction, 3 * size(m.ngeom), 3 * g)
    }

    /// Sets the sliding friction of a geom.
    pub fn set_geom_friction(&mut self, g: usize, mu: f64) {
        let m = self.model();
        num_set(m.geom_friction, 3 * size(m.ngeom), 3 * g, mu);
    }

    /// Sets the Coulomb friction of a degree of freedom (MuJoCo's frictionloss), N·m: a
    /// joint friction of the model before the first step.
    pub fn set_dof_frictionloss(&mut self, dof: usize, friction_nm: f64) {
        let m = self.model();
        num_set(m.dof_frictionloss, size(m.nv), dof, friction_nm);
    }

    /// Number of geoms, bodies, sites.
    pub fn counts(&self) -> (usize, usize, usize) {
        let m = self.model();
        (size(m.ngeom), size(m.nbody), size(m.nsite))
    }

    /// Physics timestep, s.
    pub fn timestep_s(&self) -> f64 {
        self.model().opt.timestep
    }

    // -- data arrays -----------------------------------------------------------------------
    /// qpos[i].
    pub fn qpos(&self, i: usize) -> f64 {
        num_at(self.data().qpos, size(self.model().nq), i)
    }

    /// qvel[i].
    pub fn qvel(&self, i: usize) -> f64 {
        num_at(self.data().qvel, size(self.model().nv), i)
    }

    /// sensordata[i].
    pub fn sensordata(&self, i: usize) -> f64 {
        num_at(self.data().sensordata, size(self.model().nsensordata), i)
    }

    /// Writes ctrl[i].
    pub fn set_ctrl(&mut self, i: usize, v: f64) {
        num_set(self.data().ctrl, size(self.model().nu), i, v);
    }

    /// xpos[b][k]: body frame origin in the world.
    pub fn xpos(&self, b: usize, k: usize) -> f64 {
        num_at(self.data().xpos, 3 * size(self.model().nbody), 3 * b + k)
    }

    /// xmat[b][k]: body rotation, row-major.
    pub fn xmat(&self, b: usize, k: usize) -> f64 {
        num_at(self.data().xmat, 9 * size(self.model().nbody), 9 * b + k)
    }

    /// site_xpos[s][k].
    pub fn site_xpos(&self, s: usize, k: usize) -> f64 {
        num_at(self.data().site_xpos, 3 * size(self.model().nsite), 3 * s + k)
    }

    /// geom_xpos[g][k].
    pub fn geom_xpos(&self, g: usize, k: usize) -> f64 {
        num_at(self.data().geom_xpos, 3 * size(self.model().ngeom), 3 * g + k)
    }

    /// xfrc_applied[b][k].
    pub fn xfrc_applied(&self, b: usize, k: usize) -> f64 {
        num_at(self.data().xfrc_applied, 6 * size(self.model().nbody), 6 * b + k)
    }

    /// Writes xfrc_applied[b][k].
    pub fn set_xfrc_applied(&mut self, b: usize, k: usize, v: f64) {
        num_set(self.data().xfrc_applied, 6 * size(self.model().nbody), 6 * b + k, v);
    }

    /// How many times MuJoCo has flagged a bad qacc (diverged) since the last reset.
    pub fn bad_qacc_warnings(&self) -> i32 {
        self.data().warning.get(crate::mujoco_sys::mjtWarning::mjWARN_BADQACC as usize).map_or(0, |w| w.number)
    }

    /// The contacts of the current step.
    pub fn contacts(&self) -> impl Iterator<Item = ContactGeoms> + '_ {
        let d = self.data();
        let n = usize::try_from(d.ncon).unwrap_or(0);
        let base: *const mjContact = d.contact;
        (0..if base.is_null() { 0 } else { n }).map(move |i| {
            // SAFETY: MuJoCo keeps ncon contacts at `contact` (mjData's arena) until the next step.
            let c = unsafe { &*base.add(i) };
            let g = |k: usize| usize::try_from(c.geom.get(k).copied().unwrap_or(-1)).unwrap_or(usize::MAX);
            ContactGeoms { geom: [g(0), g(1)], normal_z: c.frame.get(2).copied().unwrap_or(0.0) }
        })
    }

    /// mj_contactForce of contact i: normal force first, in the contact frame.
    pub fn contact_force(&self, i: usize) -> [f64; 6] {
        let mut out = [0.0; 6];
        let n = usize::try_from(self.data().ncon).unwrap_or(0);
        if i < n {
            // SAFETY: i < ncon; `out` holds the 6 values MuJoCo writes.
            unsafe { self.mj.lib.mj_contactForce(self.m, self.d, i as c_int, out.as_mut_ptr()) };
        }
        out
    }

    /// mj_objectVelocity of a body in the world frame: (angular, linear).
    pub fn body_velocity(&self, b: usize) -> [f64; 6] {
        let mut out = [0.0; 6];
        if b < size(self.model().nbody) {
            // SAFETY: b < nbody; `out` holds the 6 values MuJoCo writes.
            unsafe {
                self.mj.lib.mj_objectVelocity(
                    self.m,
                    self.d,
                    mjtObj::mjOBJ_BODY as c_int,
                    b as c_int,
                    out.as_mut_ptr(),
                    0,
                )
            };
        }
        out
    }
}

impl Drop for Physics {
    fn drop(&mut self) {
        if self.owned {
            // SAFETY: made by load_xml, freed once here.
            unsafe {
                self.mj.lib.mj_deleteData(self.d);
                self.mj.lib.mj_deleteModel(self.m);
            }
        }
    }
}

fn num_at(p: *const f64, len: usize, i: usize) -> f64 {
    if p.is_null() || i >= len {
        return f64::NAN;
    }
    // SAFETY: i < len, the array's size from the model.
    unsafe { *p.add(i) }
}

fn num_set(p: *mut f64, len: usize, i: usize, v: f64) {
    if !p.is_null() && i < len {
        // SAFETY: i < len, the array's size from the model.
        unsafe { *p.add(i) = v }
    }
}

fn int_at(p: *const c_int, len: usize, i: usize) -> usize {
    if p.is_null() || i >= len {
        return usize::MAX;
    }
    // SAFETY: i < len.
    usize::try_from(unsafe { *p.add(i) }).unwrap_or(usize::MAX)
}

/// The library file the `mujoco` Python package ships, in its package directory.
pub fn library_in(dir: &Path) -> Result<std::path::PathBuf, SilError> {
    let mut found: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| SilError::Library { path: dir.display().to_string(), reason: e.to_string() })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            n.starts_with("libmujoco.so") || (n.starts_with("libmujoco") && n.ends_with(".dylib")) || n == "mujoco.dll"
        })
        .collect();
    found.sort();
    found.pop().ok_or_else(|| SilError::Library {
        path: dir.display().to_string(),
        reason: "no libmujoco in the mujoco package".into(),
    })
}
