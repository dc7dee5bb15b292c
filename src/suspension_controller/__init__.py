"""suspension_controller"""
