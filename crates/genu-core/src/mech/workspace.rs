//! A run's mutable data beside the immutable [`System`] (MuJoCo's `mjData` beside `mjModel`):
//! per force element, the state its evaluation carries from one call to the next — warm
//! starts, candidate lists, walk hints, scratch buffers. The run owns its workspace and passes
//! it to every evaluation, so a system is shared freely between runs and threads; a fresh (or
//! [`Workspace::reset`]) workspace makes every element search afresh, so a run's results never
//! depend on what ran before it.

use super::split::{Helper, Item};
use super::System;
use std::any::Any;

/// One force element's per-run state, of a type only that element knows; empty until the
/// element first asks for it ([`Scratch::get`]).
#[derive(Default)]
pub struct Scratch(Option<Box<dyn Any + Send>>);

impl Scratch {
    /// The state of type `T`, made by `T::default()` when the scratch is empty (or holds
    /// another type).
    pub fn get<T: Any + Send + Default>(&mut self) -> &mut T {
        if !self.0.as_ref().is_some_and(|b| b.is::<T>()) {
            self.0 = Some(Box::new(T::default()));
        }
        self.0
            .as_mut()
            .and_then(|b| b.downcast_mut::<T>())
            .expect("the scratch holds a T: it was just set to one")
    }

    /// Forgets the state.
    pub fn clear(&mut self) {
        self.0 = None;
    }
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Scratch(set)"
        } else {
            "Scratch(empty)"
        })
    }
}

/// A run's per-element states, indexed like [`System::forces`]. It grows to the system it is
/// used with: `Workspace::default()` serves any system.
#[derive(Debug, Default)]
pub struct Workspace {
    scratch: Vec<Scratch>,
    /// The detached elements' own loads and outputs ([`super::split`]), in the elements'
    /// order: those the evaluating thread does, and those posted to the helper.
    pub(crate) own: Vec<Item>,
    pub(crate) posted: Vec<Item>,
    /// The run's helper thread, if it has one.
    pub(crate) helper: Option<Helper>,
}

impl Workspace {
    /// An empty workspace sized for `system`.
    pub fn new(system: &System) -> Workspace {
        let mut w = Workspace::default();
        w.fit(system.forces.len());
        w
    }

    /// Forgets every element's state (the next evaluation searches afresh).
    pub fn reset(&mut self) {
        self.scratch.iter_mut().for_each(Scratch::clear);
    }

    /// Has `helper` evaluate every second detached element of `system` (the first, the
    /// third, …) from the next evaluation on; `None` takes them back. The numbers are the
    /// same either way ([`super::split`]).
    pub fn set_helper(&mut self, system: &System, helper: Option<Helper>) {
        self.own.clear();
        self.posted.clear();
        self.helper = helper;
        self.fit_items(system);
    }

    /// Evaluates on the calling thread, each into its item, the detached elements it does
    /// (`posted` false) or the helper's share (`posted` true: for a workspace whose helper no
    /// longer serves).
    pub(crate) fn evaluate_here(
        &mut self,
        posted: bool,
        system: &System,
        states: &[super::BodyState],
        options: super::EvalOptions,
        want_jacobian: bool,
    ) {
        let items = if posted {
            &mut self.posted
        } else {
            &mut self.own
        };
        for item in items {
            let i = item.element;
            if self.scratch.len() <= i {
                self.scratch.resize_with(i + 1, Scratch::default);
            }
            item.evaluate(system, &mut self.scratch[i], states, options, want_jacobian);
        }
    }

    /// Takes the posted items back from `helper`, evaluated, with their per-run states.
    pub(crate) fn collect(&mut self, helper: &Helper) {
        let mut items = helper.collect();
        for item in &mut items {
            self.fit(item.element + 1);
            self.scratch[item.element] = std::mem::take(&mut item.scratch);
        }
        self.posted = items;
    }

    /// Makes the detached elements' items for `system`, split as the helper asks (nothing when
    /// they are made).
    pub(crate) fn fit_items(&mut self, system: &System) {
        let n = system.detached_count();
        if self.own.len() + self.posted.len() == n {
            return;
        }
        self.own.clear();
        self.posted.clear();
        let helped = self.helper.is_some() && n >= 2;
        for (rank, i) in (0..system.forces.len())
            .filter(|&i| system.is_detached(i))
            .enumerate()
        {
            let item = Item::new(system, i);
            if helped && rank % 2 == 0 {
                self.posted.push(item);
            } else {
                self.own.push(item);
            }
        }
    }

    /// Makes room for `elements` force elements.
    pub(crate) fn fit(&mut self, elements: usize) {
        if self.scratch.len() < elements {
            self.scratch.resize_with(elements, Scratch::default);
        }
    }

    /// The state of force element `element` (room is made for it).
    pub fn scratch(&mut self, element: usize) -> &mut Scratch {
        self.fit(element + 1);
        &mut self.scratch[element]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scratch_makes_its_state_once_and_forgets_it_on_clear() {
        let mut s = Scratch::default();
        s.get::<Vec<u32>>().push(7);
        assert_eq!(s.get::<Vec<u32>>(), &[7]);
        // another type replaces it
        assert_eq!(*s.get::<u8>(), 0);
        assert!(s.get::<Vec<u32>>().is_empty());
        s.get::<Vec<u32>>().push(1);
        s.clear();
        assert!(s.get::<Vec<u32>>().is_empty());
    }

    #[test]
    fn a_workspace_grows_to_its_elements_and_resets_them_all() {
        let mut w = Workspace::default();
        w.scratch(3).get::<Vec<u8>>().push(1);
        w.scratch(0).get::<Vec<u8>>().push(2);
        assert_eq!(w.scratch.len(), 4);
        w.reset();
        assert!(w.scratch(3).get::<Vec<u8>>().is_empty());
        assert!(w.scratch(0).get::<Vec<u8>>().is_empty());
    }
}
