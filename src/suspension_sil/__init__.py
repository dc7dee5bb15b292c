"""suspension_sil"""
