# Elastic moduli of airframe materials, for `launchdiv import` (docs/vehicle-config.md,
# "Importing from OpenRocket / RocketPy").
#
# Why this table exists: an OpenRocket file gives every material its density only. The bending
# stiffness of the airframe, EI = E·I with I the second moment of area of the tube's wall, needs
# the elastic (Young's) modulus E as well. The importer looks each shell's material up here by
# name (OpenRocket's own material names, case and spacing ignored, or one of the aliases) and
# writes the E it used, and where the number comes from, into the vehicle file it writes.
#
# E is the modulus along the tube's axis, in Pa: bending the airframe stretches one side of the
# wall and compresses the other along the axis. Each value is a typical handbook value for the
# material as rocketry uses it, not a guaranteed minimum; where the handbooks give a range the
# entry says which end was taken and why. A file given with `--materials FILE` has the same
# layout; its entries replace the ones here of the same name and add new ones.
#
# Composites and paper products vary most: a fibre layup, a resin content or a winding angle
# can change E by a factor of two or more. When the maker publishes a modulus for the actual
# tube, put it in a --materials file.
materials:
  # --- metals --------------------------------------------------------------------------------
  - name: Aluminum
    aliases: [Aluminium, Aluminum 6061, Aluminium 6061, Aluminum 6061-T6, Aluminium 6061-T6]
    elastic_modulus_Pa: 6.89e10
    source: >-
      Wrought aluminium alloys lie between 68 and 73 GPa in the aerospace and ASM handbooks;
      OpenRocket's generic "Aluminum" is read as 6061-T6, the usual alloy of rocketry tubes,
      whose handbook value is 68.9 GPa.
  - name: Aluminum 2024-T3
    aliases: [Aluminium 2024-T3, Aluminum 2024, Aluminium 2024]
    elastic_modulus_Pa: 7.31e10
    source: Handbook value of 2024-T3 sheet and tube, 73.1 GPa (aerospace materials handbooks).
  - name: Aluminum 7075-T6
    aliases: [Aluminium 7075-T6, Aluminum 7075, Aluminium 7075]
    elastic_modulus_Pa: 7.17e10
    source: Handbook value of 7075-T6, 71.7 GPa (aerospace materials handbooks).
  - name: Steel
    aliases: [Carbon steel, Mild steel]
    elastic_modulus_Pa: 2.0e11
    source: >-
      Carbon and low-alloy steels have 200 to 210 GPa in every engineering handbook; the lower
      value is taken.
  - name: Stainless steel
    aliases: [Stainless, Steel (stainless)]
    elastic_modulus_Pa: 1.93e11
    source: Austenitic stainless steels (304, 316), 193 GPa in the engineering handbooks.
  - name: Titanium
    aliases: [Ti-6Al-4V, Titanium 6Al-4V]
    elastic_modulus_Pa: 1.14e11
    source: Ti-6Al-4V, the common titanium alloy, about 114 GPa (aerospace handbooks).
  - name: Brass
    elastic_modulus_Pa: 1.0e11
    source: Common brasses (C260, C360) lie between 97 and 110 GPa; 100 GPa is taken.
  # --- composites ----------------------------------------------------------------------------
  - name: Carbon fiber
    aliases: [Carbon fibre, CFRP, Carbon]
    elastic_modulus_Pa: 6.0e10
    source: >-
      Woven (0/90) standard-modulus carbon/epoxy, 55 to 70 GPa along either fibre direction;
      60 GPa for a roll-wrapped tube. A ±45° wound tube is far softer axially (15 to 25 GPa),
      a 0° unidirectional one far stiffer (about 130 GPa).
  - name: Fiberglass
    aliases: [Fibreglass, Glass fiber, Glass fibre, G10, FR4, G10/FR4, GFRP]
    elastic_modulus_Pa: 1.8e10
    source: >-
      G10/FR4 and woven E-glass/epoxy laminates have about 17 to 24 GPa along the fibres (the
      laminate standard's G10 sheet about 18.6 GPa lengthwise); 18 GPa is taken.
  - name: Kraft phenolic
    aliases: [Phenolic, Paper phenolic]
    elastic_modulus_Pa: 7.0e9
    source: >-
      Paper-base phenolic laminates (the laminate standard's X and XX grades) have a flexural
      modulus of about 7 to 10 GPa lengthwise; the lower end is taken because a spiral-wound
      kraft tube is softer than pressed sheet.
  - name: Blue tube
    aliases: [Blue tube 2.0, Vulcanized fiber, Vulcanised fibre]
    elastic_modulus_Pa: 5.0e9
    source: >-
      "Blue Tube" is a vulcanised-fibre tubing; vulcanised fibre sheet has a tensile modulus of
      about 4 to 8 GPa in the literature and the maker publishes none, so 5 GPa is taken.
  # --- paper ---------------------------------------------------------------------------------
  - name: Cardboard
    aliases: [Paperboard, Paper tube, Kraft paper]
    elastic_modulus_Pa: 2.0e9
    source: >-
      Paperboard has about 3 to 7 GPa along its machine direction and 1 to 3 GPa across it, and
      a spiral-wound tube mixes the two: measured axial moduli of such tubes are about 1.5 to
      4 GPa. 2 GPa is taken.
  - name: Paper (office)
    aliases: [Paper]
    elastic_modulus_Pa: 3.0e9
    source: Copy paper has about 2 to 5 GPa along its machine direction; 3 GPa is taken.
  # --- plastics (nose cones, fin cans) -------------------------------------------------------
  - name: Polystyrene
    aliases: [PS, Styrene, Plastic]
    elastic_modulus_Pa: 3.0e9
    source: General-purpose moulded polystyrene, 3.0 to 3.5 GPa in polymer datasheets; 3.0 GPa.
  - name: ABS - 100% infill
    aliases: [ABS]
    elastic_modulus_Pa: 2.0e9
    source: >-
      Moulded ABS has 2.0 to 2.6 GPa; a part printed at full infill about 1.8 to 2.2 GPa;
      2.0 GPa is taken.
  - name: PLA - 100% infill
    aliases: [PLA]
    elastic_modulus_Pa: 3.0e9
    source: >-
      Moulded PLA has about 3.5 GPa; printed at full infill 2.3 to 3.3 GPa along the layers;
      3.0 GPa is taken.
  - name: PETG - 100% infill
    aliases: [PETG]
    elastic_modulus_Pa: 2.0e9
    source: PETG, about 2.0 to 2.1 GPa in polymer datasheets; 2.0 GPa.
  - name: Polycarbonate (Lexan)
    aliases: [Polycarbonate, Lexan, PC]
    elastic_modulus_Pa: 2.3e9
    source: Polycarbonate, 2.2 to 2.4 GPa in polymer datasheets; 2.3 GPa.
  - name: Acrylic
    aliases: [PMMA, Plexiglas, Perspex]
    elastic_modulus_Pa: 3.0e9
    source: Cast and extruded PMMA, 2.4 to 3.3 GPa in polymer datasheets; 3.0 GPa.
  - name: PVC
    aliases: [Rigid PVC]
    elastic_modulus_Pa: 3.0e9
    source: Rigid (unplasticised) PVC, 2.4 to 4.1 GPa in polymer datasheets; 3.0 GPa.
  - name: Delrin
    aliases: [Acetal, POM]
    elastic_modulus_Pa: 2.9e9
    source: Acetal (POM), 2.8 to 3.1 GPa in polymer datasheets; 2.9 GPa.
  - name: Nylon
    aliases: [Polyamide, PA6, PA66]
    elastic_modulus_Pa: 2.5e9
    source: Dry nylon 6 and 6/6, 2.0 to 3.0 GPa in polymer datasheets; 2.5 GPa.
  # --- woods, along the grain at 12 % moisture (the forest products laboratory's handbook) -----
  - name: Balsa
    elastic_modulus_Pa: 3.7e9
    source: Balsa of about 160 kg/m³ along the grain, about 3.7 GPa in the wood handbooks.
  - name: Basswood
    aliases: [Linden]
    elastic_modulus_Pa: 1.01e10
    source: American basswood along the grain, 10.1 GPa in the wood handbooks.
  - name: Birch
    elastic_modulus_Pa: 1.39e10
    source: Yellow birch along the grain, 13.9 GPa in the wood handbooks.
  - name: Maple
    elastic_modulus_Pa: 1.26e10
    source: Sugar maple along the grain, 12.6 GPa in the wood handbooks.
  - name: Pine
    elastic_modulus_Pa: 8.5e9
    source: Eastern white pine along the grain, 8.5 GPa in the wood handbooks.
  - name: Spruce
    elastic_modulus_Pa: 1.08e10
    source: Sitka spruce along the grain, 10.8 GPa in the wood handbooks.
  - name: Plywood (birch)
    aliases: [Plywood, Birch plywood]
    elastic_modulus_Pa: 9.0e9
    source: >-
      An estimate: about two thirds of birch's 13.9 GPa, since only the plies whose grain runs
      along the bending direction carry it well; a real plywood's value depends on its plies.
