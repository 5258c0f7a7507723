//! [`Slave`] for an FMI 2.0 co-simulation instance loaded through `vbww-fmi-import`: the
//! master drives any conforming FMU exactly as a third-party master would.

use std::path::Path;
use std::sync::Arc;

use vbww_fmi_import::{Causality as FmiCausality, Fmu, FmuPool, FmuState, Instance, VariableKind};

use crate::error::SlaveError;
use crate::slave::{Causality, Slave, SlotId, VarId, Variable};

/// One FMU instance as a slave of the master. Holds its `Fmu` (unpacked files and library,
/// its own or shared through an [`FmuPool`]) and the FMU-state handles the master's slots
/// refer to; the handles are overwritten in place (`fmi2GetFMUstate` with a non-NULL
/// state), so no state is allocated per step.
pub struct FmiSlave {
    name: String,
    guid: String,
    fmu: Arc<Fmu>,
    instance: Instance,
    variables: Vec<Variable>,
    states: Vec<FmuState>,
    refs: RefCache,
    /// Parameters set through [`FmiSlave::set_parameter`], in order: (name, value text, type name).
    parameters_set: Vec<(String, String, &'static str)>,
}

impl std::fmt::Debug for FmiSlave {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmiSlave")
            .field("name", &self.name)
            .field("fmu", &self.fmu.path())
            .finish()
    }
}

impl FmiSlave {
    /// Opens `path` and instantiates it as component `name`.
    pub fn open(name: &str, path: &Path, logging_on: bool) -> Result<FmiSlave, SlaveError> {
        let fmu = Fmu::open(path).map_err(|e| SlaveError::new(name, e.to_string()))?;
        FmiSlave::instantiate(name, Arc::new(fmu), logging_on)
    }

    /// As [`FmiSlave::open`], with the `Fmu` taken from `pool` (opened there once per file
    /// and shared by the instances of consecutive runs: a sweep's cases).
    pub fn open_in(
        pool: &FmuPool,
        name: &str,
        path: &Path,
        logging_on: bool,
    ) -> Result<FmiSlave, SlaveError> {
        let fmu = pool
            .open(path)
            .map_err(|e| SlaveError::new(name, e.to_string()))?;
        FmiSlave::instantiate(name, fmu, logging_on)
    }

    /// Instantiates `fmu` as component `name`.
    pub fn instantiate(
        name: &str,
        fmu: Arc<Fmu>,
        logging_on: bool,
    ) -> Result<FmiSlave, SlaveError> {
        let md = fmu.model_description();
        let guid = md.guid.clone();
        let variables = md
            .model_variables
            .iter()
            .map(|v| Variable {
                name: v.name.clone(),
                id: VarId(v.value_reference),
                causality: match v.causality {
                    FmiCausality::Parameter => Causality::Parameter,
                    FmiCausality::CalculatedParameter => Causality::CalculatedParameter,
                    FmiCausality::Input => Causality::Input,
                    FmiCausality::Output => Causality::Output,
                    FmiCausality::Local => Causality::Local,
                    FmiCausality::Independent => Causality::Independent,
                },
                unit: match &v.kind {
                    VariableKind::Real(r) => r.unit.clone(),
                    _ => None,
                },
                is_real: matches!(v.kind, VariableKind::Real(_)),
            })
            .collect();
        let instance = fmu
            .instantiate(name, false, logging_on)
            .map_err(|e| SlaveError::new(name, e.to_string()))?;
        Ok(FmiSlave {
            name: name.to_string(),
            guid,
            fmu,
            instance,
            variables,
            states: Vec::new(),
            refs: RefCache::default(),
            parameters_set: Vec::new(),
        })
    }

    /// The FMU this slave runs.
    pub fn fmu(&self) -> &Fmu {
        &self.fmu
    }

    /// Sets a parameter of any type from text (`"12.5"`, `"3"`, `"true"`, `"good"`), before
    /// initialisation; the error names the variable and the value.
    pub fn set_parameter(&mut self, name: &str, value: &str) -> Result<(), SlaveError> {
        let err = |m: String| SlaveError::new(self.name.clone(), m);
        let var = self
            .fmu
            .model_description()
            .variable_by_name(name)
            .ok_or_else(|| err(format!("no variable '{name}'")))?
            .clone();
        let vr = [var.value_reference];
        let bad = |what: &str| err(format!("parameter {name} = '{value}' is not {what}"));
        let kind = var.kind.type_name();
        let result = match var.kind {
            VariableKind::Real(_) => self
                .instance
                .set_real(&vr, &[value.parse().map_err(|_| bad("a number"))?]),
            VariableKind::Integer(_) | VariableKind::Enumeration(_) => self
                .instance
                .set_integer(&vr, &[value.parse().map_err(|_| bad("an integer"))?]),
            VariableKind::Boolean(_) => self
                .instance
                .set_boolean(&vr, &[value.parse().map_err(|_| bad("true or false"))?]),
            VariableKind::String(_) => self.instance.set_string(&vr, &[value]),
        };
        result.map_err(|e| err(e.to_string()))?;
        self.parameters_set
            .push((name.to_string(), value.to_string(), kind));
        Ok(())
    }

    /// The parameters set with [`FmiSlave::set_parameter`]: (name, value text, FMI type name).
    pub fn parameters_set(&self) -> &[(String, String, &'static str)] {
        &self.parameters_set
    }

    fn fail(&self, e: vbww_fmi_import::FmiError) -> SlaveError {
        SlaveError::new(self.name.clone(), e.to_string())
    }
}

impl Slave for FmiSlave {
    fn name(&self) -> &str {
        &self.name
    }

    fn guid(&self) -> &str {
        &self.guid
    }

    fn variables(&self) -> &[Variable] {
        &self.variables
    }

    fn set_reals(&mut self, ids: &[VarId], values: &[f64]) -> Result<(), SlaveError> {
        let refs = self.refs.get(ids);
        self.instance
            .set_real(refs, values)
            .map_err(|e| SlaveError::new(self.name.clone(), e.to_string()))
    }

    fn get_reals(&mut self, ids: &[VarId], values: &mut [f64]) -> Result<(), SlaveError> {
        let refs = self.refs.get(ids);
        self.instance
            .get_real(refs, values)
            .map_err(|e| SlaveError::new(self.name.clone(), e.to_string()))
    }

    fn enter_initialization(&mut self, start_time: f64, stop_time: f64) -> Result<(), SlaveError> {
        let i = &mut self.instance;
        let r = i
            .setup_experiment(None, start_time, Some(stop_time))
            .and_then(|_| i.enter_initialization_mode());
        r.map_err(|e| self.fail(e))
    }

    fn exit_initialization(&mut self) -> Result<(), SlaveError> {
        self.instance
            .exit_initialization_mode()
            .map_err(|e| self.fail(e))
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), SlaveError> {
        self.instance.do_step(t, h, false).map_err(|e| self.fail(e))
    }

    fn save_state(&mut self, slot: &mut SlotId) -> Result<(), SlaveError> {
        if slot.is_empty() {
            let state = self.instance.get_fmu_state().map_err(|e| self.fail(e))?;
            self.states.push(state);
            *slot = SlotId((self.states.len() - 1) as u32);
            return Ok(());
        }
        let state = self.states.get_mut(slot.0 as usize).ok_or_else(|| {
            SlaveError::new(self.name.clone(), format!("unknown state slot {}", slot.0))
        })?;
        self.instance
            .get_fmu_state_into(state)
            .map_err(|e| SlaveError::new(self.name.clone(), e.to_string()))
    }

    fn restore_state(&mut self, slot: SlotId) -> Result<(), SlaveError> {
        let state = self.states.get(slot.0 as usize).ok_or_else(|| {
            SlaveError::new(self.name.clone(), format!("unknown state slot {}", slot.0))
        })?;
        self.instance
            .set_fmu_state(state)
            .map_err(|e| SlaveError::new(self.name.clone(), e.to_string()))
    }

    fn set_parameter_text(&mut self, name: &str, text: &str) -> Result<(), SlaveError> {
        self.set_parameter(name, text)
    }

    fn terminate(&mut self) -> Result<(), SlaveError> {
        self.instance.terminate().map_err(|e| self.fail(e))
    }
}

/// The value references behind the master's `VarId` slices. The master passes the same
/// slices every step (its contract), so each is converted once and found again by address
/// and content: no allocation and no `unsafe` cast in the step loop.
#[derive(Debug, Default)]
struct RefCache {
    entries: Vec<(usize, Vec<u32>)>,
}

impl RefCache {
    /// Most slaves see a handful of distinct slices; beyond this the cache starts over.
    const MAX_ENTRIES: usize = 64;

    fn get(&mut self, ids: &[VarId]) -> &[u32] {
        let address = ids.as_ptr() as usize;
        let hit = self.entries.iter().position(|(a, refs)| {
            *a == address
                && refs.len() == ids.len()
                && refs.iter().zip(ids).all(|(r, id)| *r == id.0)
        });
        let index = match hit {
            Some(i) => i,
            None => {
                if self.entries.len() >= Self::MAX_ENTRIES {
                    self.entries.clear();
                }
                self.entries
                    .push((address, ids.iter().map(|id| id.0).collect()));
                self.entries.len() - 1
            }
        };
        &self.entries[index].1
    }
}
